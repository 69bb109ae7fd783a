"""The numpy engine's cross product against numpy's own, on broadcast shapes."""

import numpy as np
import pytest

from core.vector import cross


@pytest.mark.parametrize("sa, sb", [((5, 3), (5, 3)), ((4, 2, 3), (4, 1, 3)), ((3,), (6, 3)), ((2, 1, 3), (7, 3))])
def test_cross_is_numpys(sa, sb):
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=sa), rng.normal(size=sb)
    np.testing.assert_array_equal(cross(a, b), np.cross(a, b))
