"""The benchmark pages' generated figures (the report generator, benchmarks/report/): their
wording follows the interval, and they count what the records hold (test_docs checks the pages
hold them)."""

import json
from pathlib import Path

import pytest

from benchmarks.report import (
    first_30,
    first_episodes,
    index,
    pipelining,
    profiling_runs,
    reward_profiling,
    size_nstep,
    sweep_tables,
    update_budget,
    wording,
)
from benchmarks.report import records as report_records
from reacher_agent.sweeps.study import paired

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def at_the_root(monkeypatch):
    monkeypatch.chdir(ROOT)  # the records' paths are the repository's


def host_record(family=25):
    return json.dumps({"event": "host", "cpu_model": "AMD EPYC", "cpu_family": family,
                       "cpu_model_number": 1, "cpu_stepping": 1, "mkl_branch": "NONE,STRICT",
                       "torch_cpu_capability": "AVX2", "reproducibility": "machine",
                       "products_repeat_for_any_thread_count": True}) + "\n"  # fmt: skip


def test_an_interval_that_crosses_zero_is_not_resolved_whatever_its_mean():
    crossing, above, below = (
        paired([3.0, -1.0, 4.0]),
        paired([1.0, 1.2, 0.9]),
        paired([-2.0, -3.0, -2.5]),
    )
    assert wording.verdict(crossing) == "not resolved"
    assert wording.verdict(above, "later", "earlier") == "later"
    assert wording.verdict(below) == "lower"
    assert wording.verdict(paired([2.0])) == "not resolved"  # one pair: no interval
    assert wording.interval(paired([0.0, 0.0, 0.0])) == "0 on every seed"
    assert wording.interval(paired([2.0])) == "+2.00 (one pair)"
    assert wording.interval(above, with_p=True).startswith("+1.03 [")


def test_the_deployed_model_is_counted_over_every_committed_trial():
    rows = report_records.trial_rows(update_budget.UPDATE_BUDGET)
    text = update_budget.deployed_against_last()
    assert text.startswith(f"{len(rows)} trials of {len({r['setting'] for r in rows})} schedules")
    other = sum(r["final_round"]["winner"] != "last" for r in rows)
    assert f"another policy than the last in {other};" in text


def test_the_tie_rule_rounds_are_read_from_the_ballots(tmp_path):
    trial = tmp_path / "variant-three_points_seed-3"
    trial.mkdir()
    rounds = [
        {"event": "profiling", "episode": 50, "winner": "new",
         "ballots": {"old": 0, "new": 5, "mix": 0}, "scores": {"old": [1], "new": [9], "mix": [5]}},
        {"event": "profiling", "episode": 100, "winner": "old",
         "ballots": {"old": 2, "new": 1, "mix": 2},
         "scores": {"old": [38.5], "new": [30.0], "mix": [38.7]}},
    ]  # fmt: skip
    (trial / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rounds))
    assert sweep_tables.tie_rounds([tmp_path], "three_points") == [
        "seed 3 episode 100 (2-2 between old and mix, means old 38.50, mix 38.70: old)"
    ]


def test_the_findings_say_not_resolved_where_the_records_interval_crosses_zero():
    table = index.findings_table()
    restore = report_records.study("restore")
    p = restore["variant=three_points"]["vs_baseline"]["worst_drop"]
    assert p["ci_t"][0] < 0 < p["ci_t"][1]
    assert f"Worst drop three_points - vanilla {wording.interval(p)}, not resolved" in table
    # the control collapsed: "no collapse in any setting" cannot be said
    assert "the control (scope `actor_critic`, `restore: parameters`) collapses" in table


def test_a_quiet_run_is_checked_against_its_trial_bit_for_bit(tmp_path, monkeypatch):
    def run(folder, scores):
        folder.mkdir(parents=True)
        host = {
            "event": "host",
            "cpu_model": "AMD EPYC",
            "cpu_family": 25,
            "cpu_model_number": 1,
            "cpu_stepping": 1,
            "torch_threads": "adaptive",
        }
        episodes = [{"event": "episode", "scores": s, "torch_threads": 2} for s in scores]
        ends = [
            {"event": "profiling", "eval_time": 2.5},
            {"event": "solved", "episode": 2, "wall_time": 150.0},
            {"event": "final", "eval_time": 1.25, "winner": "accepted", "score": 39.0},
        ]
        records = [host, *episodes, *ends]
        (folder / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))

    quiet, trials = tmp_path / "quiet", tmp_path / "trials"
    monkeypatch.setattr(size_nstep, "SIZE_NSTEP_QUIET", quiet)
    monkeypatch.setattr(size_nstep, "SIZE_NSTEP", trials)
    run(quiet / "4x1-h128-n3_seed-0", [[1.0, 2.0], [3.0, 4.0]])
    run(trials / "4x1-h128-n3_seed-0", [[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])  # ran on after solving
    run(quiet / "4x1-h128-n3_seed-1", [[1.0, 2.0], [3.0, 4.5]])
    run(trials / "4x1-h128-n3_seed-1", [[1.0, 2.0], [3.0, 4.0]])
    run(quiet / "4x1-h128-n3_seed-2", [[1.0, 2.0]])
    text = size_nstep.size_nstep_quiet()
    rows = text.splitlines()[2:]
    assert rows[0] == ("| 4x1-h128-n3 | 0 | AMD EPYC (family 25 model 1 stepping 1) | adaptive (2) "
                       "| 2 | 2.50 min | 1.2 s, deployed accepted (39.00) | yes |")  # fmt: skip
    assert rows[1].endswith("| no |")
    assert rows[2].endswith("| (no trial) |")
    assert text.splitlines()[-3] == (
        "4x1-h128-n3: over 3 seeds, the median solved episode 2, the median wall clock to solve "
        "2.50 min (at most 2.50)"
    )
    # the round and the final round against the clock until solved plus the final round
    assert text.splitlines()[-1] == (
        "4x1-h128-n3: a profiling round took 2.5-2.5 s (3 rounds), the final round 1.2-1.2 s; "
        "together 2.5-2.5% of a run until solved"
    )


def test_the_floors_are_met_only_on_enough_seeds_and_by_their_bounds(tmp_path, monkeypatch):
    def trial(study, setting, seed, solved, final):
        folder = tmp_path / study / f"{setting}_seed-{seed}"
        folder.mkdir(parents=True)
        row = {"setting": setting, "seed": seed, "solved_episode": solved, "final_eval": final}
        (folder / "trial.json").write_text(json.dumps(row))
        (folder / "metrics.jsonl").write_text(host_record())

    report_records.trial_host.cache_clear()
    monkeypatch.setattr(size_nstep, "STUDY", tmp_path)
    monkeypatch.setattr(size_nstep, "SIZE_NSTEP", tmp_path / "size-nstep")
    monkeypatch.setattr(size_nstep, "SIZE_NSTEP_QUIET", tmp_path / "quiet")
    for seed, (mine, theirs) in enumerate([(105, 124), (110, 124), (108, 128), (112, 133)]):
        trial("size-nstep", "new", seed, mine, 39.0 + seed / 10)
        trial("size-nstep", "old", seed, theirs, 39.0)
    trial("size-nstep-goal2", "new", 0, 151, 38.0)

    def floors():
        table = size_nstep.size_nstep_floors("new", "old").splitlines()
        return {row.split(" | ")[0].lstrip("| "): row.rsplit(" | ", 1)[1] for row in table[2:]}

    marks = floors()
    assert marks["median solved episode <= 110 over 5 seeds"] == "(still to run) |"  # 4 seeds
    assert marks["`goal_speed` 2: every one of 3 seeds solves by episode 150"] == "(still to run) |"
    trial("size-nstep", "new", 4, 110, 36.5)  # a fifth seed, its deployed model under 37
    trial("size-nstep", "old", 4, 130, 39.0)
    trial("size-nstep-goal2", "new", 1, 140, 38.0)
    trial("size-nstep-goal2", "new", 2, 150, 38.0)
    marks = floors()
    assert marks["median solved episode <= 110 over 5 seeds"] == "holds |"
    assert marks["every seed's deployed model >= 37"] == "**not met** |"
    assert marks["deployed model - old's, paired, 95% lower bound > -1.0"] == "**not met** |"
    assert marks["`goal_speed` 2: every one of 3 seeds solves by episode 150"] == "**not met** |"


def test_settings_are_paired_with_any_base_in_the_measures_asked(tmp_path, monkeypatch):
    monkeypatch.setattr(size_nstep, "SIZE_NSTEP", tmp_path)
    rows = {"a": [(100, 1.0), (110, 2.0), (120, 0.5)], "b": [(104, 1.5), (115, 2.6), (124, 1.0)],
            "c": [(90, 0.0), (95, 0.0)]}  # fmt: skip
    for setting, trials in rows.items():
        for seed, (solved, drop) in enumerate(trials):
            folder = tmp_path / f"{setting}_seed-{seed}"
            folder.mkdir()
            (folder / "trial.json").write_text(json.dumps(
                {"setting": setting, "seed": seed, "solved_episode": solved,
                 "worst_drop_after_solving": drop}))  # fmt: skip
            # c's seed 1 ran on another kind of host than a's: that pair is left out
            (folder / "metrics.jsonl").write_text(host_record(23 if (setting, seed) == ("c", 1)
                                                              else 25))  # fmt: skip
    report_records.trial_host.cache_clear()
    measures = ["solved_episode", "worst_drop_after_solving"]
    text = size_nstep.size_nstep_against("a", ["b"], measures)
    header, _, row = text.splitlines()[2:]
    assert header == ("| setting | seeds paired with a | left out (another host) | solved episode "
                      "| worst drop after solving |")  # fmt: skip
    # b - a: +4, +5, +4 episodes (later: the interval is above 0); +0.5, +0.6, +0.5 in the drop
    assert row.startswith("| b | 0, 1, 2 | - | +4.33 [") and "], later |" in row
    assert row.endswith("], larger |")
    assert text.startswith("Paired by seed against a where both trials ran on one kind of host")
    every = size_nstep.size_nstep_against("a", metrics=["solved_episode"])
    assert [r.split(" | ")[1:3] for r in every.splitlines()[4:]] == [
        ["0, 1, 2", "-"],
        ["0", "1"],
    ]  # b, c
    # the same pairs in words: b later on all three; c on its one same-host seed, no interval
    assert size_nstep.against_in_words("a", "b", ["solved_episode"]) == (
        "b against a, on the 3 seeds paired (0, 1, 2): solved episode later."
    )
    assert size_nstep.against_in_words("a", "c", ["solved_episode"]).endswith(
        "on the 1 seeds paired (0): solved episode not resolved."
    )


def test_the_first_30_floors_are_met_only_on_five_seeds_within_their_bounds(tmp_path, monkeypatch):
    def trial(study, setting, seed, solved, final, scores, wall=None):
        folder = tmp_path / study / f"{setting}_seed-{seed}"
        folder.mkdir(parents=True)
        row = {"setting": setting, "seed": seed, "solved_episode": solved, "final_eval": final,
               "eval_seed": 7, "side_by_side": 2, "wall_time_to_solve": wall}  # fmt: skip
        (folder / "trial.json").write_text(json.dumps(row))
        episodes = [{"event": "episode", "episode": i + 1, "score_mean": s, "updates": 10 * i}
                    for i, s in enumerate(scores)]  # fmt: skip
        (folder / "metrics.jsonl").write_text(
            host_record() + "".join(json.dumps(r) + "\n" for r in episodes)
        )

    report_records.trial_host.cache_clear()
    for name in ("FIRST_30", "PAIRS", "GOAL_SPEED_2", "OLD_GOAL_SPEED_2"):
        monkeypatch.setattr(first_30, name, tmp_path / name)
    new, old = first_30.NEW, first_30.OLD
    early = [10.0] * 24 + [31.0] * 130  # 30 first at episode 25
    for seed, solved in enumerate([101, 102, 100, 103]):
        trial("FIRST_30", new, seed, solved, 38.5, early, wall=600.0)
        trial("FIRST_30", old, seed, solved + 9, 39.0, [10.0] * 124, wall=700.0)
    trial("GOAL_SPEED_2", new, 0, 125, 38.0, early)
    trial("OLD_GOAL_SPEED_2", old, 0, 129, 39.0, early)

    def marks():
        rows = first_30.floors_table().splitlines()[2:]
        return {r.split(" | ")[0].lstrip("| "): r.rsplit(" | ", 1)[1].rstrip(" |") for r in rows}

    assert set(marks().values()) == {"open"}  # 4 seeds, 4 pairs, 1 of 3 goal_speed 2 seeds
    trial("FIRST_30", new, 4, 107, 36.9, [10.0] * 30 + [31.0] * 100, wall=800.0)
    trial("FIRST_30", old, 4, 112, 39.0, [10.0] * 124, wall=700.0)
    for seed, (mine, theirs) in enumerate([(120, 120), (140, 133)], start=1):
        trial("GOAL_SPEED_2", new, seed, mine, 38.0, early)
        trial("OLD_GOAL_SPEED_2", old, seed, theirs, 39.0, early)
    got = marks()
    assert got["median solved episode at most 103"] == "met"  # 102 over 5 seeds
    assert got["no seed solved after episode 106"] == "not met"  # seed 4: 107
    assert got["every seed's training score at 30 by episode 30"] == "not met"  # seed 4: 31
    assert got["every deployed model 37 or more (`reacher-eval --seed 7`)"] == "not met"
    assert got["wall clock to solve at most the previous default's, paired by seed"] == "not met"
    assert got["`goal_speed` 2 no later than the previous default, by seed"] == "not met"
    # the figures come from the records: seed 4's ratio, the updates at the solved episode
    assert "0.86, 0.86, 0.86, 0.86, 1.14" in first_30.floors_table()
    assert first_30.trials(tmp_path / "FIRST_30", new)[0]["updates"] == 1000
    assert "-1.0 [" in first_30.wall_clock_table()  # (4 x (600 - 700) + 800 - 700) / 5 s


def test_a_screen_names_what_its_lever_set_beside_the_base_from_the_records(tmp_path):
    from reacher_agent.config import Config, write_config

    base = Config()
    for lever, sets in {"base": {}, "tau-0.01": {"tau": 0.01}}.items():
        folder = tmp_path / f"{lever}_seed-0"
        folder.mkdir()
        write_config(base.model_copy(update={"ddpg": base.ddpg.model_copy(update=sets)}),
                     folder / "config.yaml")  # fmt: skip
        (folder / "metrics.jsonl").write_text(
            "".join(
                json.dumps({"event": "episode", "score_mean": float(i)}) + "\n" for i in range(40)
            )
        )
    sets = first_episodes.lever_sets(tmp_path / "tau-0.01_seed-0", tmp_path / "base_seed-0")
    assert sets == "`tau` 0.01"
    table = first_episodes.screen_table(tmp_path).splitlines()
    assert table[2].startswith("| base | (the default then) | 0 | 19.0 (19.0) | 29.0 (29.0) |")
    assert "first episode >= 30" in table[0] and table[3].startswith("| tau-0.01 | `tau` 0.01 |")


def test_a_screens_minutes_and_its_base_are_read_from_the_records(tmp_path):
    def episodes(folder, scores, seconds):
        folder.mkdir(parents=True)
        (folder / "metrics.jsonl").write_text("".join(
            json.dumps({"event": "episode", "score_mean": x, "scores": [x],
                        "wall_time": seconds * (i + 1) / len(scores)}) + "\n"
            for i, x in enumerate(scores)))  # fmt: skip

    screens, trials = tmp_path / "screens", tmp_path / "trials"
    for seed in (0, 1, 2):
        episodes(screens / f"base_seed-{seed}", [1.0, 2.0], 60.0)
        episodes(screens / f"slow_seed-{seed}", [1.0, 2.0 + seed], 150.0 + 30 * seed)
        episodes(screens / f"fast_seed-{seed}", [5.0, 6.0 + seed], 60.0)  # +4, +4.5, +5
    episodes(trials / "new_seed-0", [1.0, 2.0, 3.0], 99.0)  # its first two: the base's
    episodes(trials / "new_seed-1", [1.0, 2.5, 3.0], 99.0)
    assert first_episodes.first_episodes(screens / "slow_seed-1")["minutes"] == 3.0
    assert first_episodes.screen_minutes(screens).endswith("fast 1.00x, slow 3.00x.")
    said = first_episodes.same_as_trials(screens, trials, "new")
    assert said.endswith("on seeds 0; not on 1.")  # seed 2 has no trial
    assert first_episodes.screen_outcome(screens) == (
        "Resolved above the base: fast; at no more minutes than the base: fast; both, so on "
        "to trials: fast."
    )


def test_pipelinings_verdict_in_words_is_its_records_intervals():
    d = report_records.compared("pipeline", "pipeline=True", "pipeline=False")
    text = pipelining.pipelining_in_words()
    assert f"solved episode {wording.interval(d['solved'])}, not resolved" in text
    assert f"final policy {wording.interval(d['final_eval'])}, not resolved" in text


def test_the_update_budgets_verdicts_in_words_follow_its_paired_table():
    text = update_budget.against_in_words("1x1")
    table = update_budget.update_budget_against("1x1")
    later = [r.split(" | ")[0].lstrip("| ") for r in table.splitlines() if "], later |" in r]
    assert later and text.startswith(f"Against 1x1, paired by seed, the solved episode: later: "
                                     f"{', '.join(later)};")  # fmt: skip
    assert "one seed: 20x5, 8x1, 8x1-b256" in text  # one pair each: no interval


def test_profilings_findings_read_each_verdict_from_its_paired_interval():
    d = report_records.compared("issue26-goal-speed-2", "variant=three_points", "vanilla")
    text = profiling_runs.seeds_findings()
    # the one resolved curve measure, with its direction; the worst drop not resolved
    assert f"the final training score {wording.interval(d['final'])}, lower" in text
    assert f"the worst drop {wording.interval(d['worst_drop'])}, not resolved" in text
    assert "is not reproduced here: neither is resolved smaller" in text
    # a solved episode's difference reads later or earlier, not higher or lower
    solved = report_records.compared("issue26-default", "variant=three_points", "vanilla")
    assert f"{wording.interval(solved['solved'])}, later" in reward_profiling.summary()
    assert "resolved smaller: none" in reward_profiling.which_to_use()


def test_a_steadier_curve_is_named_only_where_an_interval_excludes_zero(monkeypatch):
    below = {"mean": -5.0, "ci_t": [-8.0, -2.0], "p_t": 0.01}
    across = {"mean": -5.0, "ci_t": [-8.0, 1.0], "p_t": 0.2}
    monkeypatch.setattr(
        profiling_runs, "compared", lambda *a: {"worst_drop": across, "episodes_below": below}
    )
    monkeypatch.setattr(profiling_runs, "short", lambda key, label: label)
    found = profiling_runs.steadier([("k", "variant=three_points", "vanilla")])
    assert found == ["variant=three_points against vanilla, the episodes below 30"]
