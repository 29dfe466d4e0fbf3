"""A run's random streams (reacher_agent.training.streams): one per purpose, all from the seed,
and the environment's seeds as pure functions of the seed and a position."""

import numpy as np

from reacher_agent.training.streams import Stream, episode_seed, eval_seed, rng


def test_every_stream_is_its_own_and_the_seed_gives_it_back():
    draws = {stream: rng(7, stream).integers(0, 2**32, 4).tolist() for stream in Stream}
    assert len({tuple(d) for d in draws.values()}) == len(Stream)  # no two overlap
    assert rng(7, Stream.NOISE).integers(0, 2**32, 4).tolist() == draws[Stream.NOISE]
    assert rng(8, Stream.NOISE).integers(0, 2**32, 4).tolist() != draws[Stream.NOISE]
    assert [int(s) for s in Stream] == list(range(1, len(Stream) + 1))  # a stream keeps its number


def test_the_environment_seeds_are_functions_of_the_seed_and_the_position():
    # what a resumed run needs to replay the same goals without saved generator states
    assert episode_seed(3, 10) == episode_seed(3, 10)
    assert len({episode_seed(3, e) for e in range(1, 200)}) == 199
    assert episode_seed(3, 10) != episode_seed(4, 10)
    seeds = {eval_seed(3, r, j) for r in range(1, 6) for j in range(4)}
    assert len(seeds) == 20 and not seeds & {episode_seed(3, e) for e in range(1, 200)}
    assert isinstance(episode_seed(0, 1), int) and 0 <= episode_seed(0, 1) < 2**32
    assert np.random.default_rng(episode_seed(0, 1)).integers(10) == np.random.default_rng(
        episode_seed(0, 1)
    ).integers(10)
