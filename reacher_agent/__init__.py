"""reacher-agent: decentralized multi-arm DDPG/TD3 with reward profiling for the Unity Reacher.

Importing the package changes nothing in the process: the code paths the CPU computes with
(:mod:`reacher_agent.host.cpu_paths`), thread counts and log filters are set by the programs
that run (the console scripts, the benchmarks, the test suite), before torch loads.
"""

__version__ = "0.1.0"
