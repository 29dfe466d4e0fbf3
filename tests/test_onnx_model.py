"""The exported policy against ML-Agents' model contract (checked with onnx and onnxruntime), its
actions against the torch actor's, and reacher-export / reacher-eval of an .onnx end to end."""

import os
import subprocess
import warnings
from pathlib import Path

import numpy as np
import onnx
import onnxruntime
import pytest
import torch
from helpers import BIN, cloned_actor
from onnx import external_data_helper

from reacher_agent.config import DDPGConfig
from reacher_agent.ddpg import Learner
from reacher_agent.deploy.onnx_model import (
    OUTPUTS,
    ExportError,
    OnnxPolicy,
    check_model,
    export_policy,
    learner_from_state,
)
from reacher_agent.run.folder import model_file_name
from unity_env.spec import OBS_SCALE
from unity_env.standin import StandinReacher


def trained_like_learner(mode="fixed", seed=0, actor_hidden=(64, 32)):
    """A learner whose actor has large weights (its actions saturate, as trained ones do) and,
    for ``running``, observation statistics of its own."""
    config = DDPGConfig(actor_hidden=list(actor_hidden), critic_hidden=[16], obs_normalization=mode)
    learner = Learner(config, 33, 4, OBS_SCALE, torch.device("cpu"), seed=seed)
    with torch.no_grad():
        for p in learner.actor.parameters():
            p.normal_(0, 1.0, generator=torch.Generator().manual_seed(seed))
    learner.observe(standin_observations(200))
    return learner


def standin_observations(n, seed=0):
    """``n`` observations ``[n, 33]`` of the stand-in under random actions."""
    env = StandinReacher(num_arms=20)
    rng = np.random.default_rng(seed)
    rows = [env.reset(seed=seed)]
    while sum(len(r) for r in rows) < n:
        rows.append(env.step(rng.uniform(-1, 1, (20, 4))).obs)
    return np.concatenate(rows)[:n]


# the hidden sizes issue 48's study weighed ([128, 128] the default it chose): each model passes the
# same ML-Agents layout checks
@pytest.fixture(scope="module", params=[(64, 32), (128, 128), (256, 128), (400, 300)],
                ids=lambda sizes: "x".join(map(str, sizes)))  # fmt: skip
def exported(tmp_path_factory, request):
    learner = trained_like_learner(actor_hidden=request.param)
    path = export_policy(learner, tmp_path_factory.mktemp("model") / "Reacher.onnx")
    return learner, path


def session(path):
    return onnxruntime.InferenceSession(str(path), providers=["CPUExecutionProvider"])


def test_one_input_obs_0_with_a_dynamic_batch_and_the_five_outputs(exported):
    _, path = exported
    model = onnx.load(str(path))
    [obs] = model.graph.input
    dims = obs.type.tensor_type.shape.dim
    assert obs.name == "obs_0" and obs.type.tensor_type.elem_type == onnx.TensorProto.FLOAT
    assert dims[0].dim_param and dims[1].dim_value == 33  # [batch, 33]
    assert [o.name for o in model.graph.output] == list(OUTPUTS)
    for output in model.graph.output:
        assert output.type.tensor_type.elem_type == onnx.TensorProto.FLOAT
    assert check_model(path) == (33, 4, 9)


@pytest.mark.parametrize("batch", [1, 20, 7])
def test_shapes_and_constants_at_any_batch_size(exported, batch):
    _, path = exported
    outputs = session(path).run(None, {"obs_0": np.zeros((batch, 33), np.float32)})
    out = dict(zip(OUTPUTS, outputs, strict=True))
    assert out["continuous_actions"].shape == (batch, 4)
    assert out["deterministic_continuous_actions"].shape == (batch, 4)
    for name, value in (("version_number", 3.0), ("memory_size", 0.0),
                        ("continuous_action_output_shape", 4.0)):  # fmt: skip
        assert out[name].dtype == np.float32 and out[name].tolist() == [value]


def test_the_constants_depend_on_no_input(exported):
    _, path = exported
    model = onnx.load(str(path))
    produced_by = {o: n for n in model.graph.node for o in n.output}
    weights = {t.name: t for t in model.graph.initializer}
    for name in ("version_number", "memory_size", "continuous_action_output_shape"):
        node = produced_by[name]
        assert node.op_type == "Identity" and node.input[0] in weights  # read as a constant
        assert onnx.numpy_helper.to_array(weights[node.input[0]]).shape == (1,)


def test_opset_9_standard_operators_and_the_weights_inside_the_one_file(exported):
    _, path = exported
    model = onnx.load(str(path))
    assert [(o.domain, o.version) for o in model.opset_import] == [("", 9)]
    assert {n.domain for n in model.graph.node} == {""}
    assert {n.op_type for n in model.graph.node} == {
        "Div",
        "Gemm",
        "Relu",
        "Tanh",
        "Clip",
        "Identity",
    }
    assert not any(external_data_helper.uses_external_data(t) for t in model.graph.initializer)
    assert sorted(p.name for p in path.parent.iterdir()) == ["Reacher.onnx"]  # no .data, no temp


U = 2.0**-24  # float32's unit roundoff
TANH_ERROR = 2.0**-21  # 4.8e-7: each library's tanh approximates tanh this closely (measured:
# onnxruntime's 3.3e-7, torch's 3.2e-8 at most, on a grid of 2 million points in [-12, 12])


def rounding_bound(learner, obs):
    """How far two correct float32 evaluations of the actor may give other actions ``[n, 4]``:
    they sum the same products in other orders (onnxruntime's MLAS and torch's MKL block and
    vectorize differently, and differently on each CPU). A layer's n products and bias sum to
    within gamma_n (|W| |h| + |b|) of the exact value in any order (gamma_n = n u / (1 - n u),
    u = 2^-24; Higham, Accuracy and Stability of Numerical Algorithms, 3.1); an error in h
    reaches the next layer through |W|; ReLU and the clip do not grow errors, tanh shrinks one
    by its slope. The input scaling rounds at most twice (Sub, Mul). Both evaluations err."""
    with torch.no_grad():
        h = learner.normalizer(torch.as_tensor(obs)).double()
        error = 2 * U * h.abs()
        for layer in learner.actor.net:
            if isinstance(layer, torch.nn.Linear):
                w, b = layer.weight.double(), layer.bias.double()
                n = layer.in_features + 1
                gamma = n * U / (1 - n * U)
                error = error @ w.abs().T + gamma * ((h.abs() + error) @ w.abs().T + b.abs())
                h = h @ w.T + b
            else:
                h = layer(h)
        slope = 1 - torch.tanh((h.abs() - error).clamp(min=0)) ** 2  # the largest within reach
        return (2 * (slope * error + TANH_ERROR)).numpy()


@pytest.mark.parametrize("mode", ["fixed", "running", "none"])
def test_onnxruntime_gives_the_torch_actors_actions(tmp_path, mode):
    learner = trained_like_learner(mode, seed=1)
    path = export_policy(learner, tmp_path / "Reacher.onnx")
    obs = standin_observations(3000, seed=2)  # recorded from the stand-in
    ours = session(path).run(["continuous_actions", "deterministic_continuous_actions"],
                             {"obs_0": obs})  # fmt: skip
    difference = np.abs(ours[0] - learner.act(obs))
    bound = rounding_bound(learner, obs)
    assert (difference <= bound).all(), f"{difference.max()} where float32 allows {bound.min()}"
    np.testing.assert_array_equal(ours[0], ours[1])  # a deterministic actor: both the same
    assert np.abs(ours[0]).max() <= 1.0 and np.abs(ours[0]).max() > 0.99  # saturated, in range


def test_exporting_leaves_the_learner_as_it_was(tmp_path):
    learner = trained_like_learner()
    before = learner.state_dict()
    export_policy(learner, tmp_path / "a.onnx")
    after = learner.state_dict()
    assert all(torch.equal(before["actor"][k], after["actor"][k]) for k in before["actor"])
    assert learner.actor.training is before.get("training", True)


def test_a_learner_is_rebuilt_from_its_state_alone():
    learner = trained_like_learner(actor_hidden=(64, 32))
    config = DDPGConfig(actor_hidden=[64, 32], critic_hidden=[16])
    twin = learner_from_state(config, learner.state_dict())
    obs = standin_observations(50)
    np.testing.assert_array_equal(twin.act(obs), learner.act(obs))
    with pytest.raises(RuntimeError):  # another size: load_state_dict refuses it
        learner_from_state(DDPGConfig(actor_hidden=[8], critic_hidden=[16]), learner.state_dict())


def test_an_unwritable_path_and_a_foreign_model_get_clear_errors(tmp_path, exported):
    learner, path = exported
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if os.geteuid() != 0:  # root writes anywhere
            with pytest.raises(ExportError, match=f"cannot write {locked}/R.onnx"):
                export_policy(learner, locked / "R.onnx")
        with pytest.raises(ExportError, match="cannot write"):
            export_policy(learner, Path("/proc/R.onnx"))
    finally:
        locked.chmod(0o700)
    plain = tmp_path / "plain.onnx"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the TorchScript exporter's deprecation notice
        torch.onnx.export(torch.nn.Linear(33, 4), (torch.zeros(1, 33),), str(plain), dynamo=False)
    with pytest.raises(ExportError, match="not an ML-Agents model: its inputs are"):
        check_model(plain)
    (tmp_path / "junk.onnx").write_bytes(b"not onnx")
    with pytest.raises(ExportError, match="not a valid ONNX model"):
        check_model(tmp_path / "junk.onnx")
    with pytest.raises(ExportError, match="takes 33 observations .* environment has 99"):
        OnnxPolicy(path, obs_dim=99, act_dim=4)


def test_the_model_is_named_after_the_behavior_as_mlagents_learn_names_it():
    assert model_file_name("Reacher?team=0") == "Reacher.onnx"
    assert model_file_name("Walker") == "Walker.onnx"


# -- end to end ------------------------------------------------------------------------------

FAST = ["--set", "ddpg.actor_hidden=[32]", "--set", "ddpg.critic_hidden=[32]",
        "--set", "ddpg.buffer_size=30000", "--set", "ddpg.learning_starts=200",
        "--set", "ddpg.update_every=25", "--set", "env.num_arms=4",
        "--set", "train.torch_threads=1", "--set", "profiling.voters=2",
        "--set", "profiling.eval_episodes=2", "--set", "profiling.final_episodes=0",
        "--rerun", "off"]  # fmt: skip


def run(tool, *args):
    return subprocess.run([str(BIN / tool), *map(str, args)], capture_output=True, text=True,
                          timeout=300)  # fmt: skip


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    results = tmp_path_factory.mktemp("results")
    result = run("reacher-train", "--results-dir", results, "--run-id", "r", "--episodes", "3",
                 "--set", "checkpoint.every_episodes=2", *FAST)  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "Reacher.onnx (the policy, for Unity)" in result.stderr
    return results / "r"


def test_every_run_and_checkpoint_leaves_its_model(run_dir):
    assert check_model(run_dir / "Reacher.onnx") == (33, 4, 9)
    for checkpoint in ("episode-000002", "episode-000003"):
        assert (run_dir / "checkpoints" / checkpoint / "Reacher.onnx").is_file()
    final = (run_dir / "checkpoints" / "episode-000003" / "Reacher.onnx").read_bytes()
    assert (run_dir / "Reacher.onnx").read_bytes() == final  # the policy the run ended with


def test_reacher_export_writes_the_run_or_checkpoint_model(run_dir, tmp_path):
    (run_dir / "Reacher.onnx").unlink()
    result = run("reacher-export", run_dir)
    assert result.returncode == 0, result.stderr
    assert (
        result.stdout.startswith(f"wrote {run_dir / 'Reacher.onnx'} (")
        and "opset 9" in result.stdout
    )
    checkpoint = run_dir / "checkpoints" / "episode-000002"
    result = run("reacher-export", checkpoint, "-o", tmp_path / "deep" / "Custom.onnx")
    assert result.returncode == 0, result.stderr
    assert check_model(tmp_path / "deep" / "Custom.onnx").obs_size == 33
    missing = run("reacher-export", tmp_path / "nothing")
    assert missing.returncode == 2 and "does not exist" in missing.stderr


@pytest.fixture(scope="module")
def skilled_checkpoint(tmp_path_factory):
    """A real run's checkpoint (20 arms, the default networks) whose actor was cloned from the
    scripted controller: reacher-eval of a policy that reaches the goals."""
    results = tmp_path_factory.mktemp("skilled")
    result = run("reacher-train", "--results-dir", results, "--run-id", "s", "--episodes", "1",
                 "--set", "ddpg.update_every=1000", "--set", "profiling.variant=vanilla",
                 "--set", "train.torch_threads=1", "--rerun", "off")  # fmt: skip
    assert result.returncode == 0, result.stderr
    checkpoint = results / "s" / "checkpoints" / "episode-000001"
    state = torch.load(checkpoint / "state.pt", weights_only=True)
    learner = learner_from_state(DDPGConfig(), state["learner"])
    torch.set_num_threads(1)
    cloned_actor(learner)
    state["learner"]["actor"] = learner.actor.state_dict()
    torch.save(state, checkpoint / "state.pt")
    assert run("reacher-export", checkpoint).returncode == 0
    return checkpoint


def test_reacher_eval_of_the_onnx_scores_as_its_checkpoint(skilled_checkpoint):
    checkpoint = skilled_checkpoint
    by_torch = run("reacher-eval", checkpoint, "--episodes", "2", "--seed", "5")
    by_onnx = run("reacher-eval", checkpoint / "Reacher.onnx", "--episodes", "2", "--seed", "5")
    assert by_torch.returncode == 0 and by_onnx.returncode == 0, by_onnx.stderr
    assert by_onnx.stdout.startswith(f"model {checkpoint / 'Reacher.onnx'}")

    def mean(out):
        return float(out.stdout.splitlines()[-1].split(":")[-1])

    assert mean(by_torch) > 30  # a policy that reaches the goals
    assert mean(by_onnx) == pytest.approx(mean(by_torch), rel=0.01)
    assert "20 arms" in by_onnx.stdout  # the run's own environment (config.yaml beside it)


def test_a_checkpoint_that_does_not_fit_its_config_is_refused(run_dir, tmp_path):
    import shutil

    copy = tmp_path / "edited"
    shutil.copytree(run_dir, copy)
    config = (copy / "config.yaml").read_text().replace("algorithm: ddpg", "algorithm: td3")
    (copy / "config.yaml").write_text(config)
    result = run("reacher-export", copy)
    assert result.returncode == 1 and "does not fit the networks of" in result.stderr
    assert "Traceback" not in result.stderr
