"""The study's figures from runs' records: the paper's metrics, a long run's drops, the rounds'
decisions and the paired comparison."""

import json
import subprocess

import numpy as np
import pytest
from helpers import BIN

from reacher_agent.sweeps.curves import (
    after_reaching,
    dips_by_winner,
    equal_prefix,
    first_reaching,
    recoveries_by_winner,
    round_dips,
    round_recoveries,
    rounds_to_95,
    solved_episode,
    trailing_mean,
)
from reacher_agent.sweeps.report import format_seeds, format_table, plot_title
from reacher_agent.sweeps.study import paired, round_decisions, summarize, unfinished_trials


def test_trailing_and_solved_follow_the_definitions():
    scores = np.r_[np.zeros(50), np.full(150, 31.0)]
    assert trailing_mean(np.arange(1.0, 13.0), 10) == pytest.approx([5.5, 6.5, 7.5])
    assert first_reaching(scores) == 60  # all ten at 31 (nine and a zero make 27.9)
    assert solved_episode(scores) == 147  # 97 of the last 100 at 31: 30.07
    assert solved_episode(scores[:146]) is None
    assert rounds_to_95(scores, every=50) == pytest.approx(60 / 50)  # 95% of 31 at episode 60
    assert rounds_to_95(scores[:5], every=50) is None


def test_after_reaching_counts_the_worst_drop_and_the_episodes_below():
    scores = np.r_[np.full(20, 35.0), np.full(5, 20.0), np.full(20, 36.0)]
    after = after_reaching(scores)
    assert after["episodes_below"] == 5
    # the trailing 10-episode mean falls from 35 to 27.5 (five of its ten at 20)
    assert after["worst_drop"] == pytest.approx(7.5)
    # the trailing mean is below 30 where it holds four or five of the 20s (29.0 ending at
    # episode 24, 27.5-28.0 at 25-30) or four beside six 36s (29.6 at 31): 8 episodes
    assert after["episodes_below_trailing"] == 8
    assert after_reaching(np.full(30, 10.0)) == {"worst_drop": None, "episodes_below": None,
                                                 "episodes_below_trailing": None}  # fmt: skip


def test_the_dip_after_a_round_is_the_next_episode_against_the_five_before():
    scores = np.r_[np.full(50, 30.0), [10.0], np.full(49, 36.0), [35.0], np.full(9, 36.0)]
    # the round at 110 has no episode after it
    rounds = [{"episode": 50, "winner": "old"}, {"episode": 100, "winner": "mix"},
              {"episode": 110, "winner": "new"}]  # fmt: skip
    dips = round_dips(scores, rounds, every=50)
    assert dips == [("old", pytest.approx(20.0)), ("mix", pytest.approx(1.0))]
    assert dips_by_winner([*dips, ("old", 4.0)]) == {
        "mix": {"n": 1, "mean": pytest.approx(1.0), "max": pytest.approx(1.0)},
        "old": {"n": 2, "mean": pytest.approx(12.0), "max": pytest.approx(20.0)},
    }
    # without rounds (vanilla) the curve is read at the rounds' schedule
    assert round_dips(scores, [], every=50) == [("none", pytest.approx(20.0)),
                                                ("none", pytest.approx(1.0))]  # fmt: skip


def test_a_dip_is_followed_over_the_five_episodes_after_the_round():
    # the 5 before each round score 30; after the round at 50 the curve loses 20, 10, 5, 0, 0
    scores = np.r_[np.full(50, 30.0), [10.0, 20.0, 25.0, 30.0, 30.0], np.full(45, 30.0),
                   [28.0, 30.0, 30.0, 30.0, 30.0], np.full(3, 30.0)]  # fmt: skip
    # the round at 105 has only 3 episodes after it: left out
    rounds = [{"episode": 50, "winner": "old"}, {"episode": 100, "winner": "old"},
              {"episode": 105, "winner": "mix"}]  # fmt: skip
    recoveries = round_recoveries(scores, rounds, every=50)
    assert recoveries == [("old", pytest.approx([20.0, 10.0, 5.0, 0.0, 0.0])),
                          ("old", pytest.approx([2.0, 0.0, 0.0, 0.0, 0.0]))]  # fmt: skip
    assert recoveries_by_winner([*recoveries, ("mix", [1.0] * 5)]) == {
        "mix": {"n": 1, "mean": pytest.approx([1.0] * 5)},
        "old": {"n": 2, "mean": pytest.approx([11.0, 5.0, 2.5, 0.0, 0.0])},
    }
    # vanilla is read at the rounds' schedule, as for the dip: episodes 50 and 100 here
    assert [w for w, _ in round_recoveries(scores, [], every=50)] == ["none", "none"]


def round_(winner, ballots=None, **means):
    # two voters; unless told, both vote for the winner (ballots: old, new, mix)
    votes = (
        dict(zip(means, ballots, strict=True)) if ballots else {k: 2 * (k == winner) for k in means}
    )
    return {"winner": winner, "scores": {k: [v, v] for k, v in means.items()}, "ballots": votes}


def test_equal_prefix_counts_the_leading_episodes_scored_exactly_alike():
    a = np.array([1.0, 2.0, 3.0, 4.0])
    assert equal_prefix(a, np.array([1.0, 2.0, 3.5, 4.0])) == 2
    assert equal_prefix(a, a[:3]) == 3  # equal as far as the shorter goes
    assert equal_prefix(a, a + 1e-12) == 0  # exactly alike, not nearly


def test_round_decisions_count_replacements_of_a_worse_new_and_ties():
    rounds = [
        round_("new", old=10.0, new=20.0, mix=15.0),
        round_("mix", old=30.0, new=25.0, mix=32.0),  # mix over a worse new: +7
        round_("old", old=37.0, new=33.0, mix=36.0),  # old over a worse new: +4
        round_("old", old=39.4, new=39.4, mix=39.4, ballots=(2, 1, 2)),  # a tie kept old
        round_("new", old=35.0, new=36.0, mix=35.5, ballots=(1, 2, 2)),  # a tie went to new
    ]
    d = round_decisions(rounds)
    assert d["winners"] == {"new": 2, "mix": 1, "old": 2}
    assert d["replaced_worse_new"] == 2 and d["ties"] == 2 and d["ties_to_old"] == 1
    assert d["margin_mean"] == pytest.approx(5.5) and d["margin_max"] == pytest.approx(7.0)


def test_paired_differences_give_a_bootstrap_interval_and_the_smallest_detectable():
    out = paired([1.0, 2.0, 1.5, 0.5, 1.0])
    assert out["n"] == 5 and out["mean"] == pytest.approx(1.2)
    low, high = out["ci"]
    assert low < 1.2 < high and low > 0
    # t(0.975, 4) + t(0.80, 4) = 2.776 + 0.941 times the standard error
    assert out["mde"] == pytest.approx(3.717 * np.std([1, 2, 1.5, 0.5, 1], ddof=1) / 5**0.5, 1e-3)
    # the paired t-test: mean +- t(0.975, 4) x standard error, p from t = mean / standard error
    se = np.std([1, 2, 1.5, 0.5, 1], ddof=1) / 5**0.5
    assert out["ci_t"] == pytest.approx((1.2 - 2.776 * se, 1.2 + 2.776 * se), 1e-3)
    assert out["p_t"] == pytest.approx(0.00926, 1e-2)
    assert out["ci_t"][0] < low  # the bootstrap is the narrower at 5 pairs
    assert paired([1.0, None])["ci"] is None  # one pair: no interval


def write_run(root, name, variant, seed, scores, rounds=(), finished=True, episodes_done=None,
              solved_window=100, hosts=()):  # fmt: skip
    run = root / name
    run.mkdir(parents=True)
    (run / "config.yaml").write_text(
        f"profiling:\n  variant: {variant}\n  every_episodes: 2\ntrain:\n  seed: {seed}\n"
        f"  solved_window: {solved_window}\n"
    )
    lines = [{"event": "host", **h} for h in hosts]
    lines += [
        {"event": "episode", "episode": i + 1, "score_mean": s, "episode_time": 1.0}
        for i, s in enumerate(scores)
    ]
    lines += [{"event": "profiling", "eval_time": 0.1, **r} for r in rounds]
    (run / "metrics.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines))
    point = {"profiling.variant": variant, "train.seed": seed}
    if finished:  # the sweep writes trial.json when a trial is done
        info = {"point": point, "final_eval": 30.0 + seed}
        if episodes_done is not None:
            info["episodes_done"] = episodes_done
        (run / "trial.json").write_text(json.dumps(info))


def test_a_sweep_folder_is_grouped_by_setting_and_compared_with_vanilla_by_seed(tmp_path):
    rng = np.random.default_rng(0)
    for seed in range(4):
        base = 30 + rng.normal(0, 1, 40)
        write_run(tmp_path, f"v{seed}", "vanilla", seed, base.tolist())
        rounds = [dict(round_("old", old=37.0, new=33.0), episode=2)]
        write_run(tmp_path, f"t{seed}", "three_points", seed, (base + 1).tolist(), rounds)
    write_run(tmp_path, "t4", "three_points", 4, [1.0] * 5, finished=False)  # still running
    table = summarize(tmp_path)
    assert unfinished_trials(tmp_path) == ["t4"]
    assert list(table) == ["variant=vanilla", "variant=three_points"]
    row = table["variant=three_points"]
    assert row["seeds"] == [0, 1, 2, 3] and row["curves"].shape == (4, 40)
    assert row["vs_baseline"]["final"]["mean"] == pytest.approx(1.0)
    assert row["vs_baseline"]["final_eval"]["mean"] == pytest.approx(0.0)
    assert row["replaced_worse_new"] == 4
    assert row["overhead_pct"] == pytest.approx(100 * 0.1 / 40)  # one 0.1 s round in 40 s
    assert table["variant=vanilla"]["variability_reduction_pct"] == pytest.approx(0.0)
    assert row["equal_prefix"] == {"baseline": {0: 0, 1: 0, 2: 0, 3: 0}}  # base + 1 throughout
    rows = format_seeds(table).splitlines()
    assert len(rows) == 2 + 8 and rows[-1].startswith("| variant=three_points | 3 |")
    assert rows[-1].endswith("| 33.00 | 2:old |")  # its final policy, its round


def test_summarize_names_the_trials_it_left_out(tmp_path):
    for seed in range(2):
        write_run(tmp_path, f"v{seed}", "vanilla", seed, [30.0 + seed] * 20)
    write_run(tmp_path, "v2", "vanilla", 2, [1.0] * 3, finished=False)
    write_run(tmp_path, "t0", "three_points", 0, [31.0] * 20,
              [dict(round_("mix", old=30.0, new=25.0, mix=32.0), episode=2)])  # fmt: skip
    out = subprocess.run([str(BIN / "reacher-sweep"), "summarize", str(tmp_path), "--rounds"],
                         capture_output=True, text=True)  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "variant=vanilla (2 seeds, 20 episodes)" in out.stdout
    assert "left out, not finished yet: v2" in out.stdout
    assert "| variant=three_points | 0 | 2 | 30.00 | 25.00 | **32.00** | mix |" in out.stdout
    # three_points' one round, at episode 2, has fewer than 5 episodes before it
    assert "each of the 5 episodes against the 5 before: -" in out.stdout


def test_a_trial_being_extended_is_read_to_the_length_its_marker_gives(tmp_path):
    # a trial that finished 20 episodes and is now running on to a bigger budget: its marker
    # (and its final policy's score) belong to episode 20, not to the curve it has reached since
    write_run(tmp_path, "v0", "vanilla", 0, [30.0] * 20 + [10.0] * 5, episodes_done=20)
    write_run(tmp_path, "v1", "vanilla", 1, [30.0] * 20, episodes_done=20)
    row = summarize(tmp_path)["variant=vanilla"]
    assert row["episodes"] == 20 and row["curves"].shape == (2, 20)
    assert row["final_mean"] == pytest.approx(30.0)  # not the 10.0s it has run since


def test_a_folder_of_plain_runs_is_summarized_whole(tmp_path):
    for seed in range(2):
        write_run(tmp_path, f"v{seed}", "vanilla", seed, [30.0] * (20 + seed), finished=False)
    table = summarize(tmp_path)
    assert table["all"]["seeds"] == [0, 1] and table["all"]["episodes"] == 20
    assert unfinished_trials(tmp_path) == []


def test_settings_run_as_sweeps_of_their_own_are_one_table_compared_by_seed(tmp_path):
    # the study's folder (vanilla, three_points), and a setting's own sweep with fewer seeds
    study, own = tmp_path / "study", tmp_path / "own"
    for seed in range(3):
        write_run(study, f"v{seed}", "vanilla", seed, [30.0] * 20)
        write_run(study, f"t{seed}", "three_points", seed, [31.0] * 20)
    for seed in range(2):
        write_run(own, f"s{seed}", "three_points", seed, [30.0] * 10 + [25.0 + seed] * 10)
        info = json.loads((own / f"s{seed}" / "trial.json").read_text())
        info["point"] = {"profiling.scope": "actor_critic", "train.seed": seed}
        (own / f"s{seed}" / "trial.json").write_text(json.dumps(info))
    table = summarize([study, own], against=["variant=three_points"])
    assert list(table) == ["variant=vanilla", "variant=three_points", "scope=actor_critic"]
    row = table["scope=actor_critic"]
    assert row["seeds"] == [0, 1]
    # finals 25 and 26: their sample standard deviation (n - 1), not the population's 0.5
    assert row["final_std"] == pytest.approx(np.std([25.0, 26.0], ddof=1))
    assert row["vs_baseline"]["final"]["mean"] == pytest.approx(-4.5)  # 25.5 - 30, 2 pairs
    assert row["vs_baseline"]["final"]["n"] == 2
    assert row["vs_others"]["variant=three_points"]["final"]["mean"] == pytest.approx(-5.5)
    # below 30 after reaching it: 10 episodes for each seed, none for the others
    assert row["vs_others"]["variant=three_points"]["episodes_below"]["mean"] == 10
    assert table["variant=three_points"]["vs_others"] == {}  # not against itself
    # the pairing: equal to vanilla's curve of its seed for the 10 episodes before they part
    assert row["equal_prefix"] == {"baseline": {0: 10, 1: 10}, "variant=three_points": {0: 0, 1: 0}}
    command = [str(BIN / "reacher-sweep"), "summarize", str(study), str(own), "--against",
               "variant=three_points"]  # fmt: skip
    out = subprocess.run(command, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "    vs variant=three_points, final: -5.50 over 2 paired seeds" in out.stdout
    assert "    vs baseline, episodes_below: +10.00 over 2 paired seeds" in out.stdout
    assert (
        "paired: vs baseline, the curves are equal for the first [10, 10] episodes (seeds [0, 1])"
        in out.stdout
    )
    with pytest.raises(ValueError, match="no group 'variant=lookback' to compare with"):
        summarize([study, own], against=["variant=lookback"])
    with pytest.raises(ValueError, match=r"two runs of variant=\w+ have seed 0"):
        summarize([study, study])


def test_the_solved_episodes_are_compared_by_seed(tmp_path):
    for seed, (late, early) in enumerate([(8, 6), (9, 6), (7, 7)]):
        # solved (trailing 3-episode mean >= 30) at episode `late`, or `early`
        for name, variant, at in (("v", "vanilla", late), ("t", "three_points", early)):
            scores = [0.0] * (at - 3) + [30.0] * 7
            write_run(tmp_path, f"{name}{seed}", variant, seed, scores, solved_window=3)
    table = summarize(tmp_path)
    solved = table["variant=three_points"]["vs_baseline"]["solved"]
    assert solved["n"] == 3 and solved["mean"] == pytest.approx((-2 - 3 + 0) / 3)


def host(model="Xeon", mkl="AVX512,STRICT", torch_kernels="AVX512", reproducibility="machine"):
    return {"cpu_model": model, "mkl_branch": mkl, "torch_cpu_capability": torch_kernels,
            "reproducibility": reproducibility,
            "products_repeat_for_any_thread_count": True}  # fmt: skip


def test_the_table_says_which_paired_runs_computed_on_different_code_paths(tmp_path):
    amd = host("EPYC", "NONE,STRICT", "AVX2")
    every = [host(reproducibility="every_cpu", mkl="COMPATIBLE", torch_kernels="AVX2"),
             host("EPYC", "COMPATIBLE", "AVX2", "every_cpu")]  # fmt: skip
    cases = {0: ([host()], [host()]), 1: ([host()], [amd]), 2: ([every[0]], [every[1]]),
             3: ([], [amd]), 4: ([host()], [host(), amd])}  # fmt: skip
    for seed, (here, there) in cases.items():
        write_run(tmp_path, f"v{seed}", "vanilla", seed, [30.0] * 20, hosts=here)
        write_run(tmp_path, f"t{seed}", "three_points", seed, [31.0] * 20, hosts=there)
    row = summarize(tmp_path)["variant=three_points"]
    # seed 1: another CPU; 2: every_cpu on both, comparable; 3: not recorded; 4: resumed on AMD
    assert row["different_paths"] == {"baseline": [1, 4]}
    assert row["resumed_on_other_paths"] == [4]
    text = format_table(summarize(tmp_path))
    assert "vs baseline, the runs of seeds [1, 4] computed on different code paths" in text
    assert "the runs of seeds [4] were resumed on other code paths" in text


def test_a_plot_title_too_long_for_the_figure_is_wrapped_and_keeps_every_word():
    names = " + ".join(
        ["restore-goal-speed-2", "restore-goal-speed-2-full", "restore-goal-speed-2-parameters"]
    )
    title = f"{names}: mean +- std over seeds"
    lines = plot_title(title).split("\n")
    assert len(lines) == 2 and all(len(line) <= 72 for line in lines)
    assert " ".join(lines) == title
    assert plot_title("short: mean +- std over seeds") == "short: mean +- std over seeds"


def test_the_table_names_the_hosts_of_its_runs_with_family_model_and_stepping(tmp_path):
    zen2 = {**host("AMD EPYC", "NONE,STRICT", "AVX2"), "cpu_family": 23, "cpu_model_number": 49,
            "cpu_stepping": 0}  # fmt: skip
    write_run(tmp_path, "v0", "vanilla", 0, [30.0] * 20, hosts=[zen2])
    write_run(tmp_path, "v1", "vanilla", 1, [30.0] * 20, hosts=[host("AMD EPYC")])
    write_run(tmp_path, "v2", "vanilla", 2, [30.0] * 20)  # before runs recorded their host
    table = summarize(tmp_path)
    assert table["variant=vanilla"]["hosts"] == [
        "AMD EPYC (family 23 model 49 stepping 0)",
        "AMD EPYC (family not recorded)",
    ]
    assert ("hosts: AMD EPYC (family 23 model 49 stepping 0); AMD EPYC (family not recorded)"
            in format_table(table))  # fmt: skip
