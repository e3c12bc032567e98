"""The uniform stream shared by consensus timers and network faults: the Generator's own draws."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from world.random_stream import BLOCK, uniforms


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**64 - 1), n=st.integers(0, 3 * BLOCK + 7))
def test_uniforms_are_the_generators_draws_in_order_whatever_the_block(seed, n):
    got = list(itertools.islice(uniforms(np.random.default_rng(seed)), n))
    assert got == np.random.default_rng(seed).random(n).tolist()
    assert all(type(u) is float and 0.0 <= u < 1.0 for u in got)


def test_a_seed_tuple_gives_its_own_stream():
    a = list(itertools.islice(uniforms(np.random.default_rng((3, 1))), 10))
    b = list(itertools.islice(uniforms(np.random.default_rng((3, 2))), 10))
    assert a == np.random.default_rng((3, 1)).random(10).tolist() and a != b
