"""The trained policy as an ML-Agents model: ``<Behavior>.onnx``, the file a Unity project's
Behavior Parameters take (its Model field), and the same file run by onnxruntime.

The contract, from ML-Agents' exporter (``model_serialization.py``, ``networks.py``) and its
C# loaders (``SentisModelParamLoader.cs``, ``TensorGenerator.cs``, ``ApplierImpl.cs``),
Releases 20-23:

- one input ``obs_0``: float32 ``[batch, obs_size]``, the batch axis dynamic; no other input
  (the loader refuses names it does not know);
- outputs ``version_number`` = [3] (the MLAgents2_0 layout), ``memory_size`` = [0],
  ``continuous_actions`` ``[batch, act_size]``, ``continuous_action_output_shape`` =
  [act_size], ``deterministic_continuous_actions`` ``[batch, act_size]``; the three constants
  float32 of shape [1], depending on no input; Unity applies the actions unclipped, so they
  lie in [-1, 1] (the actor's tanh, then a clip); for this deterministic actor both action
  outputs are the actor's action;
- opset 9 (ML-Agents' own exporter's), standard-domain operators only, the weights inside the
  one file (``mlagents-learn`` copies only the ``.onnx``);
- everything between the raw observation and the action, the observation scaling included.

The exporter is torch's TorchScript one at opset 9, what ML-Agents uses. torch 2.13 marks it
deprecated; its successor (``dynamo=True``) stays at opset 18 below opset 15, writes external
weights and adds inputs unless told otherwise, takes 2 s instead of 0.03 s and prints its
progress. :func:`check_model` checks every written file against the contract.
"""

from __future__ import annotations

import copy
import os
import tempfile
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple, NoReturn

import numpy as np
import torch
from torch import nn

from reacher_agent.config import DDPGConfig
from reacher_agent.ddpg import Learner
from reacher_agent.ddpg.networks import Actor, ObsNormalizer

if TYPE_CHECKING:
    import onnx

MODEL_EXPORT_VERSION = 3.0  # ML-Agents' MLAgents2_0 layout; its loaders accept 2 and 3
OPSET = 9
INPUT = "obs_0"
OUTPUTS = (
    "version_number",
    "memory_size",
    "continuous_actions",
    "continuous_action_output_shape",
    "deterministic_continuous_actions",
)
CONSTANTS = ("version_number", "memory_size", "continuous_action_output_shape")
# Operators the exported actors use, all in Unity's inference engines (Barracuda, Sentis,
# Inference Engine): MLP layers, the three observation scalings, the outputs.
OPERATORS = {"Gemm", "Relu", "Tanh", "Div", "Sub", "Mul", "Add", "Sqrt", "Reciprocal", "Clip",
             "Identity", "Constant", "Cast"}  # fmt: skip


class ExportError(RuntimeError):
    """A model that cannot be written or is not what Unity's loader takes; the message says
    which file and why."""


class MLAgentsActor(nn.Module):
    """The actor with its observation scaling, giving ML-Agents' five outputs."""

    def __init__(self, actor: Actor, normalizer: ObsNormalizer, act_dim: int) -> None:
        super().__init__()
        self.actor = actor
        self.normalizer = normalizer
        self.register_buffer("version_number", torch.tensor([MODEL_EXPORT_VERSION]))
        self.register_buffer("memory_size", torch.tensor([0.0]))
        self.register_buffer("continuous_action_output_shape", torch.tensor([float(act_dim)]))

    def forward(self, obs_0: torch.Tensor) -> tuple[torch.Tensor, ...]:
        # Unity applies actions unclipped, and runtimes' tanh can round past 1 (onnxruntime
        # gives 1.0000001 for a saturated unit): the clip keeps them in [-1, 1].
        action = torch.clamp(self.actor(self.normalizer(obs_0)), -1.0, 1.0)
        return (
            self.version_number,
            self.memory_size,
            action,
            self.continuous_action_output_shape,
            action,
        )


def export_policy(
    learner: Learner, path: Path, actor_params: dict[str, torch.Tensor] | None = None
) -> Path:
    """Write the learner's actor (or an actor of its shape with ``actor_params``, its
    ``state_dict()``'s form: an earlier policy), observation scaling included, as an ML-Agents
    model at ``path`` (atomically: a reader never sees half a file); returns the path."""
    path = Path(path)
    obs_dim = int(learner.normalizer.scale.shape[0])
    act_dim = int(learner.actor.net[-1].out_features)
    # copies on the CPU: the learner's own modules stay where they are, untouched
    actor, normalizer = copy.deepcopy(learner.actor).cpu(), copy.deepcopy(learner.normalizer).cpu()
    if actor_params is not None:
        actor.load_state_dict(actor_params)
    module = MLAgentsActor(actor, normalizer, act_dim).eval()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(prefix=path.name, suffix=".partial", dir=path.parent)
        os.close(handle)
    except OSError as error:
        raise ExportError(f"cannot write {path}: {error.strerror}") from None
    try:
        with warnings.catch_warnings():
            # the TorchScript exporter's deprecation notice: chosen on purpose (module docstring)
            warnings.simplefilter("ignore")
            with torch.no_grad():
                torch.onnx.export(
                    module,
                    (torch.zeros(1, obs_dim, device="cpu"),),
                    temporary,
                    input_names=[INPUT],
                    output_names=list(OUTPUTS),
                    opset_version=OPSET,
                    dynamic_axes={
                        INPUT: {0: "batch"},
                        "continuous_actions": {0: "batch"},
                        "deterministic_continuous_actions": {0: "batch"},
                    },
                    dynamo=False,
                )
        check_model(temporary)
        os.replace(temporary, path)
    except OSError as error:
        raise ExportError(f"cannot write {path}: {error.strerror or error}") from None
    finally:
        if os.path.exists(temporary):
            os.remove(temporary)
    return path


class ModelInfo(NamedTuple):
    obs_size: int
    act_size: int
    opset: int


def _shape(value_info: onnx.ValueInfoProto) -> list[int | str]:
    return [d.dim_param or d.dim_value for d in value_info.type.tensor_type.shape.dim]


def check_model(path: Path | str) -> ModelInfo:
    """The model's sizes, or an :class:`ExportError` naming the first part of the contract
    (module docstring) it breaks."""
    # onnx loads here, at the first checkpoint, not at the start of every command (its
    # ml_dtypes extension alone takes seconds to import on some CPUs)
    import onnx
    from onnx import external_data_helper

    try:
        model = onnx.load(str(path), load_external_data=False)
        onnx.checker.check_model(model)
    except Exception as error:  # onnx raises several types for unreadable or invalid files
        raise ExportError(f"{path} is not a valid ONNX model: {error}") from None

    def fail(why: str) -> NoReturn:
        raise ExportError(f"{path} is not an ML-Agents model: {why}")

    inputs = [
        i for i in model.graph.input if i.name not in {t.name for t in model.graph.initializer}
    ]
    if [i.name for i in inputs] != [INPUT]:
        fail(f"its inputs are {[i.name for i in inputs]}, not [{INPUT!r}]")
    obs_shape = _shape(inputs[0])
    if len(obs_shape) != 2 or isinstance(obs_shape[1], str) or not isinstance(obs_shape[0], str):
        fail(f"{INPUT} has shape {obs_shape}, not [batch, obs_size] with a dynamic batch")
    outputs = {o.name: o for o in model.graph.output}
    if sorted(outputs) != sorted(OUTPUTS):
        fail(f"its outputs are {sorted(outputs)}, not {sorted(OUTPUTS)}")
    act_shape = _shape(outputs["continuous_actions"])
    if len(act_shape) != 2 or not isinstance(act_shape[1], int):
        fail(f"continuous_actions has shape {act_shape}, not [batch, act_size]")
    opsets = {o.domain: o.version for o in model.opset_import}
    if set(opsets) - {"", "ai.onnx"} or not 9 <= opsets.get("", opsets.get("ai.onnx", 0)) <= 15:
        fail(f"its operator sets are {opsets}; Unity takes the standard domain, opset 9-15")
    used = {node.op_type for node in model.graph.node}
    if used - OPERATORS or any(node.domain not in ("", "ai.onnx") for node in model.graph.node):
        fail(f"it uses operators {sorted(used - OPERATORS)} outside {sorted(OPERATORS)}")
    external = [
        t.name for t in model.graph.initializer if external_data_helper.uses_external_data(t)
    ]
    if external:
        fail(f"weights {external} are kept in other files; mlagents-learn copies only the .onnx")
    return ModelInfo(int(obs_shape[1]), int(act_shape[1]), opsets.get("", opsets.get("ai.onnx")))


def learner_from_state(config: DDPGConfig, state: dict[str, Any]) -> Learner:
    """A learner holding a checkpoint's ``learner`` state, sized from that state (the
    observation scaling holds the observation size, the actor's last layer the action size),
    so no environment is needed."""
    scale = state["normalizer"]["scale"]
    last = max(
        (k for k in state["actor"] if k.endswith(".weight")), key=lambda k: int(k.split(".")[1])
    )
    act_dim = int(state["actor"][last].shape[0])
    learner = Learner(config, len(scale), act_dim, scale.numpy(), torch.device("cpu"), seed=0)
    learner.load_state_dict(state)
    return learner


class OnnxPolicy:
    """An exported model run by onnxruntime, as a policy of the loop (deterministic).

    Args:
        path: the ``.onnx`` file.
        obs_dim, act_dim: what the environment gives and takes (checked against the model).
    """

    def __init__(self, path: Path, obs_dim: int, act_dim: int) -> None:
        import onnxruntime  # loads only when a model is run

        info = check_model(path)
        if (info.obs_size, info.act_size) != (obs_dim, act_dim):
            raise ExportError(
                f"{path} takes {info.obs_size} observations and gives {info.act_size} actions; "
                f"the environment has {obs_dim} and {act_dim}"
            )
        options = onnxruntime.SessionOptions()
        options.intra_op_num_threads = 1  # a small model: threads would only wait for each other
        self.session = onnxruntime.InferenceSession(
            str(path), options, providers=["CPUExecutionProvider"]
        )

    def reset(self) -> None:
        pass

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        feed = {INPUT: np.ascontiguousarray(obs, dtype=np.float32)}
        return self.session.run(["deterministic_continuous_actions"], feed)[0]
