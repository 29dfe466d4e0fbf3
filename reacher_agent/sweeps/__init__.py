"""Many runs: the sweep file (:mod:`~reacher_agent.sweeps.spec`), its trials scheduled on Ray
(:mod:`~reacher_agent.sweeps.scheduler`), and the study's table from their records
(:mod:`~reacher_agent.sweeps.study`) as text, Markdown and a plot
(:mod:`~reacher_agent.sweeps.report`). The sweep's driver and its Ray workers never load torch:
each trial is a ``reacher-train`` of its own."""
