"""Moved: mlagents-envs' protobuf modules, rebuilt, now in :mod:`unity_env.wire.api1`.
The old name stays, with a DeprecationWarning."""

from unity_env._moved import moved

moved(__name__, "unity_env.wire.api1", globals())
