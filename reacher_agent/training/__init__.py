"""One training run: its composition root (:mod:`~reacher_agent.training.wiring`, which builds a
:class:`~reacher_agent.training.run.Run`), the :class:`~reacher_agent.training.trainer.Trainer`
that runs it, the episode loop
(:mod:`~reacher_agent.training.episode`), profiling's rollouts, the environment from the
configuration, the run folder and its lock (:mod:`~reacher_agent.training.folder`), random
streams, checkpoints, stop signals, the thread count and the CPU's code paths, and the
conditions (environment parameters) each episode meets.

Importing this package loads nothing: each module is imported where it is used (the commands
parse their arguments before torch loads).
"""
