"""The training algorithm: the :class:`~reacher_agent.training.trainer.Trainer` (the phases of a
run: episodes, profiling rounds, checkpoints, the solved test, the final round), the episode
loop (:mod:`~reacher_agent.training.episode`), profiling's rollouts, the random streams every
episode and round draws from, and the conditions (environment parameters) each episode meets.
One run is built in :mod:`reacher_agent.run`; the process it runs in is set up by
:mod:`reacher_agent.host`.

Importing this package loads nothing: each module is imported where it is used (the commands
parse their arguments before torch loads).
"""
