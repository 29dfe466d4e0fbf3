"""What runs in the trainer's process to talk to a Unity player (a build, the Editor, the stand-in
build): the port it listens on (:mod:`.port`), a client per protocol (:mod:`.api1` through
mlagents-envs, :mod:`.api4` for ML-Agents 0.4), launching a build and learning what it speaks
(:mod:`.launch`), the adapter that makes a player an :class:`~unity_env.arms.ArmsEnv`
(:mod:`.unity`), several environments for one learner and their workers (:mod:`.multi`), and
restarting what crashes (:mod:`.restarts`). Nothing here imports the player's side
(:mod:`unity_env.player_side`); the tests hold that (an import contract).
"""
