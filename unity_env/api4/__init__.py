"""ML-Agents 0.4 players (communication version "API-4"), such as the 2018 Udacity Reacher.

:mod:`unity_env.api4.messages` holds 0.4's messages, built from its own definitions
(``communicator_objects.txtpb``); :mod:`unity_env.api4.environment` speaks the exchange, behind
the same low-level API as ``mlagents_envs.UnityEnvironment``, so that
:class:`unity_env.unity.UnityReacher` trains on either.
"""
