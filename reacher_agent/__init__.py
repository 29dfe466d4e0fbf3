"""reacher-agent: decentralized multi-arm DDPG/TD3 with reward profiling for the Unity Reacher."""

__version__ = "0.1.0"
