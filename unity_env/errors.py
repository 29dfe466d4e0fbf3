"""Every error of ``unity_env`` that the trainer's side raises, in one place, as mlagents-envs
keeps its own in ``exception.py``. Importing it loads nothing but this module (not
mlagents-envs, not MuJoCo), so a caller can catch them cheaply.

Three kinds, by what the run does about them:

- :class:`UnityBuildError`: the build cannot be started or talked to (a path, a port, a
  version, a parameter it lacks); the message says what to do, and nothing was trained;
- :class:`EnvironmentCrashed`: it died or misbehaved mid-episode in a way a restart may mend;
  the run restarts it (``env.unity.max_restarts``) and plays the episode again;
- :class:`EnvironmentFault`: what a restart cannot mend; the run saves and stops, saying how to
  go on.
"""

from __future__ import annotations


class UnityBuildError(RuntimeError):
    """The build cannot be started or talked to; the message says what to do. (Here, not in
    unity_env.trainer_side.unity, so that catching it does not load mlagents-envs.)"""


class EnvironmentCrashed(RuntimeError):
    """The environment died or misbehaved mid-episode in a way a restart may mend (a build that
    exits or stops answering, NaN in what it sends); ``restart()`` brings it back and the
    episode is played again."""


class EnvironmentFault(RuntimeError):
    """The environment misbehaved in a way a restart cannot mend (another build at the same
    path, a player closed by hand, an unstable simulation, a build that cannot be brought
    back): a run saves a checkpoint and stops with this message, which says what to do."""


class PortTaken(UnityBuildError):
    """The port the trainer listens on for the build is held by another process."""


class IncompatibleBuild(UnityBuildError):
    """The player speaks a protocol version this trainer does not (or not the one asked for)."""


class NoConnection(UnityBuildError):
    """The player did not connect in time."""


class UnknownParameters(UnityBuildError):
    """Environment parameters the build has no reset parameter for."""


class BuildCrashed(UnityBuildError, EnvironmentCrashed):
    """The build died or stopped answering in the middle of a run (it can be restarted)."""


class NoAgents(EnvironmentCrashed):
    """The build stopped sending its arms' steps (a scene that reloaded, agents disabled): a
    restart may bring them back."""


class BuildExited(EnvironmentFault):
    """The build exited by itself with status 0 mid-episode: its window was closed, or it quit.
    That is someone's decision, not a crash, so the run does not launch it again; it saves and
    stops."""


class SpecChanged(EnvironmentFault):
    """The build the run relaunched is not the one it trained on (other sizes or behavior)."""


class EditorStopped(EnvironmentFault):
    """The Unity Editor left Play mode (Stop pressed, the Editor closed or crashed) or failed
    mid-run. Only a person can start it again, so the run saves and stops, and says how to go
    on: never a relaunch, never another port."""


class BadValues(EnvironmentCrashed):
    """The build sent NaN or Inf in an observation or a reward. In Unity that is most often one
    arm's physics blowing up (PhysX under large torques), which a fresh launch does not repeat,
    and no such value reached the learner: the build is restarted and the episode played
    again, as after a crash; if it comes back every time, the run stops (max_restarts)."""
