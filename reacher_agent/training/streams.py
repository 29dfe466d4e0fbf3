"""A run's random streams. Every random stream is seeded from ``train.seed`` and a number from one
table, :class:`Stream`, so streams never overlap by accident; the environment seeds are pure
functions of the seed and a position (episode, round), so a resumed run replays the same goals
without saving the environment's random state.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class Stream(IntEnum):
    """The run's random streams: ``numpy.random.default_rng([train.seed, stream])``."""

    NOISE = 1  # every arm's exploration noise
    REPLAY = 2  # which transitions a batch holds
    EPISODE_SEEDS = 3  # the environment's seed for each training episode
    EVAL_SEEDS = 4  # the environment's seeds for each profiling round
    MIX_LAMBDA = 5  # profiling's mixing weight
    WARMUP = 6  # the warm-up's uniform actions
    ENV_PARAMS = 7  # a training episode's values of the varying env.params
    ROUND_PARAMS = 8  # a profiling round's values of them (one set for all its episodes)


def rng(seed: int, stream: Stream) -> np.random.Generator:
    return np.random.default_rng([seed, int(stream)])


def episode_seed(seed: int, episode: int) -> int:
    """The environment seed of training episode ``episode`` (1-based)."""
    sequence = np.random.SeedSequence([seed, int(Stream.EPISODE_SEEDS), episode])
    return int(sequence.generate_state(1)[0])


def eval_seed(seed: int, round_: int, episode: int) -> int:
    """The environment seed of evaluation episode ``episode`` of profiling round ``round_``."""
    sequence = np.random.SeedSequence([seed, int(Stream.EVAL_SEEDS), round_, episode])
    return int(sequence.generate_state(1)[0])
