"""One run: its composition root (:mod:`~reacher_agent.run.wiring`, which builds every part from
the configuration and wires them into a :class:`~reacher_agent.run.run.Run`), its folder and
lock (:mod:`~reacher_agent.run.folder`), its checkpoints, and its environment made from the
configuration (:mod:`~reacher_agent.run.environments`).

Importing this package loads nothing: each module is imported where it is used.
"""
