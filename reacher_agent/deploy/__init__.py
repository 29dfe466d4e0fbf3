"""A trained policy: run deterministically (:mod:`~reacher_agent.deploy.evaluation`), as an
ML-Agents ONNX model (:mod:`~reacher_agent.deploy.onnx_model`), loaded from a checkpoint and
scored or exported (:mod:`~reacher_agent.deploy.policies`), chosen among a run's snapshots
(:mod:`~reacher_agent.deploy.selection`), by a run's last round
(:mod:`~reacher_agent.deploy.final_round`), and scored over several environments
(:mod:`~reacher_agent.deploy.robustness`)."""
