"""campaign.streams against numpy's own generators: the same bits, not close numbers (a sample's
inputs must not depend on whether its index was drawn alone or in a block)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from campaign.streams import uniforms


def reference(seed: int, index, D: int) -> np.ndarray:
    return np.stack([np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(int(i),))).random(D)
                     for i in index])


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), index=st.lists(st.integers(0, 2**32 - 1), min_size=1, max_size=20),
       D=st.integers(1, 12))
def test_blocks_draw_numpys_bits(seed, index, D):
    np.testing.assert_array_equal(uniforms(seed, np.array(index), D), reference(seed, index, D))


def test_indices_and_seeds_beyond_32_bits_and_an_empty_block():
    """Wider entropy words take numpy's objects; the block API stays the same."""
    for seed, index in ((2**40 + 3, [1, 2]), (5, [2**33, 7])):
        np.testing.assert_array_equal(uniforms(seed, np.array(index), 3), reference(seed, index, 3))
    assert uniforms(1, np.array([], np.int64), 4).shape == (0, 4)
