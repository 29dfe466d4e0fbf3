"""The MuJoCo stand-in for the Unity ML-Agents Reacher build."""

from unity_env.standin.env import StandinReacher

__all__ = ["StandinReacher"]
