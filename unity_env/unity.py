"""Moved: The Unity adapter (UnityReacher) now in :mod:`unity_env.trainer_side.unity`.
The old name stays, with a DeprecationWarning."""

from unity_env._moved import moved

moved(__name__, "unity_env.trainer_side.unity", globals())
