"""The programs a build-side process runs: the stand-in build (``reacher-standin-build``), which the
trainer launches as it launches a Unity player. One loop (:mod:`.loop`), a protocol on it each
(:mod:`.api1`, a current player; :mod:`.api4`, an ML-Agents 0.4 player as 0.4.0's C# behaves),
and the program (:mod:`.cli`). It shares only the wire formats (:mod:`unity_env.wire`) and the
stand-in's physics with the trainer's side.
"""
