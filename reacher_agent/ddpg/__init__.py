"""The learner the reward profiling wraps: decentralized multi-arm DDPG, or TD3.

Parameters and replay are shared by all arms; exploration noise is per arm.
"""

from reacher_agent.ddpg.learner import Learner
from reacher_agent.ddpg.noise import OUNoise
from reacher_agent.ddpg.policy import ExplorationPolicy, GreedyPolicy, NoiseSchedule, Policy
from reacher_agent.ddpg.profiled import Profiled
from reacher_agent.ddpg.replay import Batch, ReplayBuffer

__all__ = [
    "Batch",
    "ExplorationPolicy",
    "GreedyPolicy",
    "Learner",
    "NoiseSchedule",
    "OUNoise",
    "Policy",
    "Profiled",
    "ReplayBuffer",
]
