"""The process and the machine a program runs on, set up by the program (the commands, the
benchmarks, the tests' conftest), never by importing the library: the CPU's code paths, chosen
before torch loads (:mod:`~reacher_agent.host.cpu_paths`), torch's thread count under load
(:mod:`~reacher_agent.host.threads`), and what SIGINT, SIGTERM and SIGHUP do
(:mod:`~reacher_agent.host.stopping`).

Importing this package loads nothing: each module is imported where it is used.
"""
