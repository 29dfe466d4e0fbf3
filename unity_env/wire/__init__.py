"""The wire formats of the two protocols a Reacher player may speak, which both sides use.

- :mod:`unity_env.wire.api1`: communication API 1.x (ML-Agents Release 1 and later), the
  messages of mlagents-envs 0.28, rebuilt at import for the current protobuf;
- :mod:`unity_env.wire.api4`: ML-Agents 0.4's API-4 (the 2018 Udacity Reacher), its own
  definitions (``api4_communicator_objects.txtpb``) in a descriptor pool of their own.
"""
