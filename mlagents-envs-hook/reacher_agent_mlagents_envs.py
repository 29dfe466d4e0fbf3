"""Makes a plain ``import mlagents_envs`` work in an environment that has reacher-agent.

Why this exists: mlagents-envs 0.28's generated protobuf modules fail on the protobuf this
project installs ("Descriptors cannot be created directly") unless ``unity_env`` has put its
rebuilding import hook in front of them (``unity_env/wire/api1.py``). A user's script
that imports ``mlagents_envs`` first would fail. The package's ``.pth`` file (both files are
in the repository's ``mlagents-envs-hook/`` folder; the wheel and the editable install alike
put them into site-packages) runs :func:`install` at interpreter start-up. That only puts the tiny
finder below on ``sys.meta_path``: it costs microseconds and imports nothing. The first import
of ``mlagents_envs`` then imports ``unity_env`` (which installs the real hook) and goes on as
normal. This file is copied, not linked, by an editable install: reinstall after changing it.
"""

import sys


class _ImportUnityEnvFirst:
    """On the first import of ``mlagents_envs``: remove itself, then import ``unity_env``."""

    @classmethod
    def find_spec(cls, fullname, path=None, target=None):
        if fullname != "mlagents_envs":
            return None
        sys.meta_path.remove(cls)
        import unity_env  # noqa: F401  (installs unity_env.wire.api1's hook)

        return None  # mlagents_envs itself is found the normal way


def install() -> None:
    # first, so that it sees the import before the path finder finds mlagents_envs; until then
    # it costs every import one comparison of names
    if _ImportUnityEnvFirst not in sys.meta_path and "mlagents_envs" not in sys.modules:
        sys.meta_path.insert(0, _ImportUnityEnvFirst)
