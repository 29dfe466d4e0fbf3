"""Moved: Several environments for one learner now in :mod:`unity_env.trainer_side.multi`.
The old name stays, with a DeprecationWarning."""

from unity_env._moved import moved

moved(__name__, "unity_env.trainer_side.multi", globals())
