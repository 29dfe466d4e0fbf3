"""The learner's update against its matrix-multiply floor, measured the same way in one process,
on 1 and 2 torch threads (issue 23).

    python -m benchmarks.timings.bench_update                  # the default learner
    python -m benchmarks.timings.bench_update --algorithm td3
    python -m benchmarks.timings.bench_update --hidden 128 128  # actor and critic [128, 128]
    python -m benchmarks.timings.bench_update --reproducibility every_cpu --threads 1

The code paths are ``train.reproducibility``'s (``machine``, each CPU's fastest, by default;
``reacher_agent.host.cpu_paths``), chosen before torch loads; under ``machine`` an
``MKL_CBWR`` or ``ATEN_CPU_CAPABILITY`` set in the environment is kept.

Three figures per thread count, each the median over ``--blocks`` interleaved blocks of
``--steps`` calls (so that drift on a shared machine cancels):

- ``sample + update``: what ``StoreAndLearn`` does per gradient step: a batch drawn from a
  filled replay buffer, then ``Learner.update``;
- ``update``: ``Learner.update`` on a batch drawn beforehand;
- ``update, torch.optim``: the same with ``torch.optim.Adam(fused=True)`` in place of the
  learner's ``FusedAdam`` (the same kernel and bits; what torch.optim's wrapper costs);
- ``GEMM floor``: the update's matrix products alone, as plain ``torch.mm`` into preallocated
  outputs, no autograd, no optimizer: for DDPG 28 of them (every forward and backward product
  of the critic and actor losses; TD3 adds a second critic's, and makes the actor loss's
  products every ``policy_delay``-th call only, as its update does).

``update / floor`` is then what autograd, Adam, the soft updates and the bookkeeping cost
besides the products, and what the products cost more in a chain of dependent products on
fresh data than repeated on data in cache. (Until issue 48 the learner took its gradients by
hand; the figures of that path are in docs/benchmarks, "The update".)
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import time

from benchmarks.runner import choose_cpu_paths
from reacher_agent.host import cpu_paths

if __name__ == "__main__":  # the program's code paths (--reproducibility), before torch loads
    choose_cpu_paths()

import numpy as np
import torch

from reacher_agent.config import DDPGConfig
from reacher_agent.ddpg import Learner, ReplayBuffer
from unity_env.spec import ACT_DIM, OBS_DIM, OBS_SCALE


def gemm_shapes(
    cfg: DDPGConfig, obs: int, act: int, td3: bool
) -> tuple[list[tuple[int, int, int]], list[tuple[int, int, int]]]:
    """(m, k, n) of every matrix product of one update, ``[m, k] @ [k, n]``: those of the
    critic loss (every update), and those of the actor loss (every ``policy_delay``-th for
    TD3)."""
    b = cfg.batch_size
    actor = [obs, *cfg.actor_hidden, act]
    critic = [obs + act, *cfg.critic_hidden, 1]
    critics = 2 if td3 else 1

    def forward(sizes):
        return [(b, sizes[i], sizes[i + 1]) for i in range(len(sizes) - 1)]

    def backward(sizes, weights: bool, first_input: bool):
        shapes = []
        for i in reversed(range(len(sizes) - 1)):
            if weights:  # dW = dY^T X: [out, b] @ [b, in]
                shapes.append((sizes[i + 1], b, sizes[i]))
            if i > 0 or first_input:  # dX = dY W: [b, out] @ [out, in]
                shapes.append((b, sizes[i + 1], sizes[i]))
        return shapes

    shapes = forward(actor) + critics * forward(critic)  # the target: next action, next Q
    shapes += critics * (forward(critic) + backward(critic, True, False))  # the critic loss
    actor_loss = forward(actor) + forward(critic)  # Q(s, actor(s))
    actor_loss += backward(critic, False, True) + backward(actor, True, False)
    return shapes, actor_loss


def timed(fn, steps: int) -> float:
    started = time.perf_counter()
    for _ in range(steps):
        fn()
    return (time.perf_counter() - started) / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algorithm", choices=["ddpg", "td3"], default="ddpg")
    parser.add_argument("--hidden", type=int, nargs="+", help="actor and critic hidden sizes")
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--blocks", type=int, default=15)
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--reproducibility", choices=cpu_paths.CHOICES, default="machine",
                        help="the code paths (train.reproducibility)")  # fmt: skip
    args = parser.parse_args()
    sizes = (
        {} if args.hidden is None else {"actor_hidden": args.hidden, "critic_hidden": args.hidden}
    )
    cfg = DDPGConfig(algorithm=args.algorithm, **sizes)
    learner = Learner(cfg, OBS_DIM, ACT_DIM, OBS_SCALE, torch.device("cpu"), seed=0)
    rng = np.random.default_rng(0)
    # 200 000 transitions of plausible magnitudes, added as 20 arms add them (n-step windows
    # run along an arm's rows), the episodes 1000 decisions long
    replay = ReplayBuffer(200_000, OBS_DIM, ACT_DIM, cfg.n_step, cfg.gamma)
    arms = 20
    for decision in range(200_000 // arms):
        obs = (rng.standard_normal((arms, OBS_DIM)) * OBS_SCALE).astype(np.float32)
        ended = np.full(arms, float((decision + 1) % 1000 == 0), dtype=np.float32)
        replay.add(obs, rng.uniform(-1, 1, (arms, ACT_DIM)).astype(np.float32),
                   rng.random(arms).astype(np.float32) * 0.1, obs,
                   np.zeros(arms, dtype=np.float32), ended)  # fmt: skip
    batch = replay.sample(cfg.batch_size, rng)
    with_torch_optim = Learner(cfg, OBS_DIM, ACT_DIM, OBS_SCALE, torch.device("cpu"), seed=0)
    with_torch_optim.actor_optimizer = torch.optim.Adam(
        with_torch_optim.actor.parameters(), lr=cfg.actor_lr, fused=True
    )
    with_torch_optim.critic_optimizer = torch.optim.Adam(
        with_torch_optim.critics.parameters(), lr=cfg.critic_lr, fused=True
    )
    critic_shapes, actor_shapes = gemm_shapes(cfg, OBS_DIM, ACT_DIM, args.algorithm == "td3")
    delay = cfg.policy_delay if args.algorithm == "td3" else 1
    shapes = critic_shapes + actor_shapes
    critic_gemms, actor_gemms = (
        [(torch.randn(m, k), torch.randn(k, n), torch.empty(m, n)) for m, k, n in part]
        for part in (critic_shapes, actor_shapes)
    )
    flops = sum(2 * m * k * n for m, k, n in critic_shapes)
    flops += sum(2 * m * k * n for m, k, n in actor_shapes) / delay  # per update, on average
    calls = itertools.count(1)

    def floor() -> None:  # as the update: the actor loss's products every delay-th call
        for a, b, out in critic_gemms + (actor_gemms if next(calls) % delay == 0 else []):
            torch.mm(a, b, out=out)

    cases = {
        "sample + update": lambda: learner.update(replay.sample(cfg.batch_size, rng)),
        "update": lambda: learner.update(batch),
        "update, torch.optim": lambda: with_torch_optim.update(batch),
        "GEMM floor": floor,
    }  # fmt: skip
    print(f"{args.algorithm}, batch {cfg.batch_size}, actor {cfg.actor_hidden}, critic "
          f"{cfg.critic_hidden}: {len(shapes)} matrix products (those of the actor loss every "
          f"{delay}), {flops / 1e6:.1f} MFLOP per "
          f"update; torch {torch.__version__}, {torch.backends.cpu.get_cpu_capability()} "
          f"kernels, MKL {cpu_paths.mkl_branch()}")  # fmt: skip
    for threads in args.threads:
        torch.set_num_threads(threads)
        for fn in cases.values():
            timed(fn, args.steps)  # warm-up
        results: dict[str, list[float]] = {name: [] for name in cases}
        for _ in range(args.blocks):
            for name, fn in cases.items():
                results[name].append(timed(fn, args.steps))
        medians = {name: statistics.median(v) for name, v in results.items()}
        gflops = flops / medians["GEMM floor"] / 1e9
        print(f"{threads} thread{'s' if threads > 1 else ''}: " + ", ".join(
            f"{name} {ms * 1e3:.2f} ms" for name, ms in medians.items())
            + f"; update / floor {medians['update'] / medians['GEMM floor']:.2f}x"
            + f"; floor {gflops:.1f} GFLOP/s")  # fmt: skip


if __name__ == "__main__":
    main()
