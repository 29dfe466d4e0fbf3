"""Configuration: defaults, strict validation with messages naming section and key, --set."""

from pathlib import Path

import pytest
import yaml

from reacher_agent.config import (
    Config,
    ConfigError,
    apply_overrides,
    build_config,
    load_config,
    read_run_config,
    saved_config,
    write_config,
)

ROOT = Path(__file__).resolve().parents[1]


def test_configs_reacher_yaml_holds_exactly_the_defaults():
    assert load_config(ROOT / "configs" / "reacher.yaml") == Config()


def test_defaults_are_the_papers_table_but_where_the_studies_chose():
    d = Config().ddpg
    assert (d.actor_lr, d.critic_lr, d.buffer_size, d.gamma, d.ou_sigma) == (
        1e-3,
        1e-3,
        1_000_000,
        0.99,
        0.2,
    )
    # the paper's batch is 128; the update-budget study (docs/benchmarks) chose 256
    assert (d.batch_size, d.gradient_steps) == (256, 1)
    # the paper's [400, 300] and one-step targets; the size and n-step study chose these
    assert (d.actor_hidden, d.critic_hidden, d.n_step) == ([128, 128], [128, 128], 3)
    # the paper's tau 0.005 and the update budget's one update every 4 decisions; the first-30
    # study chose tau 0.02, every 2 decisions while the last episode scored below 30, every 8 after
    assert (d.tau, d.early_update_every, d.early_score, d.update_every) == (0.02, 2, 30.0, 8)


def test_unknown_key_names_key_and_section():
    with pytest.raises(ConfigError, match="unknown key 'lerning_rate' in section 'ddpg'"):
        build_config({"ddpg": {"lerning_rate": 0.1}})


def test_unknown_section_lists_the_sections():
    with pytest.raises(ConfigError, match="unknown section 'trian'.*env, ddpg, train"):
        build_config({"trian": {}})


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (
            {"ddpg": {"batch_size": 0}},
            r"ddpg\.batch_size: Input should be greater than 0 \(got 0\)",
        ),
        ({"ddpg": {"tau": 1.5}}, r"ddpg\.tau: Input should be less than or equal to 1"),
        ({"train": {"episodes": "many"}}, r"train\.episodes: Input should be a valid integer"),
        ({"ddpg": {"algorithm": "sac"}}, r"ddpg\.algorithm: Input should be 'ddpg' or 'td3'"),
        ({"ddpg": {"device": "tpu"}}, r"ddpg\.device: must be auto, cpu, cuda or cuda:N"),
        ({"env": {"params": {"goal_sise": 1}}}, r"env\.params: unknown environment parameter"),
        ({"env": {"params": {"goal_size": -1}}}, r"env\.params: environment parameter 'goal_size'"),
    ],
)
def test_bad_values_name_section_and_key(data, message):
    with pytest.raises(ConfigError, match=message):
        build_config(data)


def test_several_errors_are_all_reported():
    with pytest.raises(ConfigError) as info:
        build_config({"ddpg": {"batch_size": -1, "gamma": 2}})
    assert "ddpg.batch_size" in str(info.value) and "ddpg.gamma" in str(info.value)


def test_env_params_are_completed_with_the_build_defaults():
    config = build_config({"env": {"params": {"goal_speed": 2}}})
    assert config.env.params == {
        "goal_size": 5.0,
        "goal_speed": 2.0,
        "gravity": 9.81,
        "deviation": 0.0,
        "deviation_freq": 0.0,
    }


def test_set_overrides_parse_yaml_values():
    data = apply_overrides(
        {"ddpg": {"tau": 0.1}},
        [
            "ddpg.actor_lr=3e-4",
            "train.stop_when_solved=false",
            "ddpg.actor_hidden=[64, 64]",
            "env.params.goal_speed=2",
        ],
    )
    config = build_config(data)
    assert config.ddpg.actor_lr == 3e-4 and config.ddpg.tau == 0.1
    assert config.train.stop_when_solved is False
    assert config.ddpg.actor_hidden == [64, 64]
    assert config.env.params["goal_speed"] == 2.0


@pytest.mark.parametrize("bad", ["ddpg", "ddpg.tau", "=3", "ddpg..tau=1"])
def test_malformed_set_is_an_error(bad):
    with pytest.raises(ConfigError, match="--set expects section.key=value"):
        apply_overrides({}, [bad])


def test_unreadable_and_invalid_files(tmp_path):
    with pytest.raises(ConfigError, match="cannot read config file"):
        load_config(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("ddpg: [unclosed")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(bad)
    listy = tmp_path / "list.yaml"
    listy.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="must hold a mapping"):
        load_config(listy)


def test_resolved_config_round_trips_through_yaml(tmp_path):
    config = build_config({"ddpg": {"algorithm": "td3"}, "train": {"seed": 7}})
    write_config(config, tmp_path / "config.yaml")
    assert yaml.safe_load((tmp_path / "config.yaml").read_text())["train"]["seed"] == 7
    assert load_config(tmp_path / "config.yaml") == config


def test_a_bare_yaml_off_means_off():
    assert build_config({"rerun": {"mode": False}}).rerun.mode == "off"
    assert build_config(apply_overrides({}, ["rerun.mode=off"])).rerun.mode == "off"


@pytest.mark.parametrize(
    ("env", "pipeline", "pipelined"),
    [
        ({}, "auto", False),  # one stand-in, in the learner's process
        ({"kind": "unity"}, "auto", None),  # a build: measured in the run
        ({"num_envs": 2}, "auto", None),
        ({}, True, True),
        ({"kind": "unity"}, False, False),
        ({"kind": "unity"}, True, True),
    ],
)
def test_pipeline_auto_is_measured_where_the_environment_steps_apart(env, pipeline, pipelined):
    config = build_config({"env": env, "train": {"pipeline": pipeline}})
    assert config.pipelined is pipelined


def test_pipeline_takes_true_false_or_auto():
    assert Config().train.pipeline == "auto"
    with pytest.raises(ConfigError, match="train.pipeline: must be true, false or auto"):
        build_config({"train": {"pipeline": "sometimes"}})


@pytest.mark.parametrize(
    "profiling, restore, warned",
    [
        ({}, "parameters", False),
        ({"scope": "actor_critic"}, "full", False),  # the study's: full goes with actor_critic
        ({"scope": "actor_critic", "restore": None}, "full", False),
        ({"scope": "actor", "restore": "full"}, "full", False),
        ({"scope": "actor_critic", "restore": "parameters"}, "parameters", True),  # asked for
    ],
)
def test_restore_follows_the_scope_unless_asked_and_asking_for_parameters_warns(
    profiling, restore, warned
):
    config = build_config({"profiling": profiling})
    assert config.profiling.restore == restore
    assert bool(config.warnings) == warned
    if warned:
        assert "30-35 points lower (8 of 8 rounds" in config.warnings[0]
    # what a run writes out and resumes from says the same
    assert build_config(config.to_dict()).profiling.restore == restore


def test_the_papers_preset_is_its_table_exactly():
    paper = load_config(ROOT / "configs" / "paper.yaml")
    d, p = paper.ddpg, paper.profiling
    assert (d.actor_hidden, d.critic_hidden) == ([400, 300], [400, 300])
    assert (d.actor_lr, d.critic_lr, d.batch_size, d.buffer_size) == (1e-3, 1e-3, 128, 1_000_000)
    # one update per decision, throughout
    assert (d.update_every, d.gradient_steps, d.early_update_every, d.n_step) == (1, 1, None, 1)
    assert (d.tau, d.gamma) == (0.005, 0.99)
    # OU sigma 0.2 in every episode
    assert {
        round(max(d.ou_sigma_min, d.ou_sigma * d.ou_sigma_decay**e), 12) for e in range(300)
    } == {0.2}
    assert (p.variant, p.every_episodes, p.eval_episodes, p.voters) == ("three_points", 50, 5, 5)
    # everything else is the default
    rest = {k: v for k, v in paper.to_dict().items() if k not in ("ddpg", "profiling")}
    assert rest == {k: v for k, v in Config().to_dict().items() if k not in ("ddpg", "profiling")}


def test_the_previous_default_is_one_config_away():
    previous = load_config(ROOT / "configs" / "previous-default.yaml")
    d = previous.ddpg
    assert (d.update_every, d.gradient_steps, d.early_update_every, d.tau) == (4, 1, None, 0.005)
    # and nothing else differs from today's default
    default = Config().to_dict()
    differs = {(section, key) for section, values in previous.to_dict().items()
               for key, value in values.items() if default[section][key] != value}  # fmt: skip
    assert differs == {("ddpg", "update_every"), ("ddpg", "early_update_every"), ("ddpg", "tau")}


def test_a_saved_config_from_before_a_key_keeps_the_value_its_run_computed_with():
    # ddpg.n_step came with 1 and became 3 by default: a run saved before it resumes on 1
    old = Config().to_dict()
    del old["ddpg"]["n_step"]
    assert build_config(saved_config(old)).ddpg.n_step == 1
    assert build_config(old).ddpg.n_step == 3  # a config file a user writes takes the default
    newer = Config().to_dict()
    newer["ddpg"]["n_step"] = 5
    assert saved_config(newer) == newer
    assert "n_step" not in old["ddpg"]  # the data read is left as it was
    # every command that reads a run's config.yaml reads it so (train, export, select, eval's
    # report, the sweep summaries): the v1 run folder's, from before n_step
    v1 = ROOT / "tests" / "data" / "v1-run" / "config.yaml"
    assert build_config(read_run_config(v1)).ddpg.n_step == 1
    # ddpg.early_update_every came off and became 2: a run saved before it updates as it did
    del old["ddpg"]["early_update_every"]
    assert build_config(saved_config(old)).ddpg.early_update_every is None
    assert build_config(read_run_config(v1)).ddpg.early_update_every is None


def test_a_saved_config_with_a_removed_key_reads_where_it_computed_as_runs_do_now():
    # ddpg.layer_norm came and went on 2026-12-25: a run that saved false reads as today's
    saved = Config().to_dict()
    saved["ddpg"]["layer_norm"] = False
    assert build_config(saved_config(saved)) == Config()
    assert "layer_norm" in saved["ddpg"]  # the data read is left as it was
    with pytest.raises(ConfigError, match="unknown key 'layer_norm' in section 'ddpg'"):
        build_config(saved)  # a config file a user writes with it is refused by name
    # one that trained with it cannot be computed now: said, not silently read as false
    saved["ddpg"]["layer_norm"] = True
    with pytest.raises(ConfigError, match=r"ddpg.layer_norm is True in this run's config.yaml"):
        saved_config(saved)
