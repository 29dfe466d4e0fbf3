"""reacher-agent: decentralized multi-arm DDPG/TD3 with reward profiling for the Unity Reacher."""

import os

# MKL's matrix products, bit for bit the same for any number of threads and any batch size
# (Intel's "strict conditional numerical reproducibility"): the learner's thread count adapts
# to the load (reacher_agent.threads) without changing results. Set before torch loads MKL; a
# value the user set is kept.
os.environ.setdefault("MKL_CBWR", "AUTO,STRICT")

__version__ = "0.1.0"
