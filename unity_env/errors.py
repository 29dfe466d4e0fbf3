"""What goes wrong with a Unity player, as the trainer's side raises it.

(The classes every environment shares, :class:`~unity_env.arms.UnityBuildError`,
:class:`~unity_env.arms.EnvironmentCrashed` and :class:`~unity_env.arms.EnvironmentFault`, live
in :mod:`unity_env.arms`, so that catching them loads nothing of mlagents-envs.)
"""

from __future__ import annotations

from unity_env.arms import EnvironmentCrashed, EnvironmentFault, UnityBuildError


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
