"""Moved: the stand-in build's program is :mod:`unity_env.player_side.cli` (since 2026-12-25).
This name stays, with a DeprecationWarning, for what imports it and for the ``Reacher.x86_64``
scripts that ``reacher-standin-build --install`` laid down before, which run
``python -m unity_env.standin_build``: run as a program, it runs the stand-in build."""

from unity_env._moved import moved

moved(__name__, "unity_env.player_side.cli", globals())

if __name__ == "__main__":
    entry()  # noqa: F821 (one of the names moved() brought)
