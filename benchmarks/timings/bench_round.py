"""What one profiling round of the default run costs: its 4 evaluation episodes on the 20-arm
stand-in (three_points, 5 voters, E=5), with the candidates acting as the learner has them act
(``Learner.policy_with``: a copy of the actor per candidate) against
``torch.func.functional_call`` on the live actor (how they acted before 2026-12-18), side by side.

    python -m benchmarks.timings.bench_round               # as recorded in docs/benchmarks

Rounds of the two alternate (``--repeats`` each), one torch thread, the transitions stored as in
a run; both give the same returns (checked), so only the time differs.
"""

from __future__ import annotations

import argparse
import statistics
import time

from benchmarks.runner import choose_cpu_paths

if __name__ == "__main__":  # the program's code paths, before torch loads
    choose_cpu_paths()

import torch

from reacher_agent.config import build_config
from reacher_agent.consensus import plan_evaluation, split_voters
from reacher_agent.ddpg import Learner, Profiled, ReplayBuffer
from reacher_agent.run.environments import make_arms_env
from reacher_agent.training.rollouts import CandidateRollouts
from unity_env.spec import OBS_SCALE


def functional_call_policy(learner: Learner):
    """The policy of given parameters by functional_call on the live actor (the old way)."""

    def policy_with(params):
        actor = params.actor

        @torch.no_grad()
        def act(obs):
            x = learner.normalizer(torch.as_tensor(obs, dtype=torch.float32))
            return torch.func.functional_call(learner.actor, actor, (x,)).numpy()

        return act

    return policy_with


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(1)
    config = build_config({})
    env = make_arms_env(config)
    learner = Learner(config.ddpg, 33, 4, OBS_SCALE, torch.device("cpu"), seed=0)
    replay = ReplayBuffer(config.ddpg.buffer_size, 33, 4)
    base = learner.profiled("actor")
    with torch.no_grad():  # three different candidates, as in a round
        candidates = {name: Profiled(actor={k: v + 0.01 * i for k, v in base.actor.items()})
                      for i, name in enumerate(("old", "new", "mix"))}  # fmt: skip
    plan = plan_evaluation(split_voters(20, 5), 3, 5)
    ways = {"policy_with": learner.policy_with, "functional_call": functional_call_policy(learner)}
    times: dict[str, list[float]] = {name: [] for name in ways}
    returns = {}
    for _ in range(args.repeats):
        for name, policy_with in ways.items():
            rollouts = CandidateRollouts(env, policy_with, seed=0, store=replay)
            started = time.perf_counter()
            scored = rollouts(candidates, plan, 1)
            times[name].append(time.perf_counter() - started)
            returns[name] = scored.returns
    env.close()
    assert returns["policy_with"] == returns["functional_call"], "the two ways scored differently"
    for name, t in times.items():
        print(f"{name:16s} round {statistics.median(t):6.2f} s (median of {len(t)}; "
              f"{plan.episodes} episodes, {plan.episodes * 1000} decisions)")  # fmt: skip
    ratio = statistics.median(times["policy_with"]) / statistics.median(times["functional_call"])
    print(f"policy_with / functional_call: {ratio:.2f}x; the same returns")


if __name__ == "__main__":
    main()
