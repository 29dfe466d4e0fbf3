"""Shared by every test module: ``unity_env`` first, so that mlagents-envs' protobuf modules are
rebuilt for the installed protobuf (unity_env.mlagents_protobuf) whatever a test imports first,
as the console scripts do."""

import unity_env  # noqa: F401
