"""Local operators restricted to the support's bounding box equal the whole-grid operators.

The agent's per-replan layers (configuration-space inflation, the target-state dilation, the
reward's maximum filter) run inside :func:`semsearch.planning.mdp.support_box`, so their cost
follows the explored part of a building-size map; these properties pin that the restriction
changes no value, against the whole-array scipy operators as the reference.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy import ndimage

from semsearch._arrays import support_box
from semsearch.agent import _disk
from semsearch.planning.mdp import inflate

sides = st.integers(1, 40)


def sparse_masks(p_true: float = 0.05):
    """Masks that are mostly False, with their True cells in a random sub-box."""

    @st.composite
    def build(draw):
        h, w = draw(sides), draw(sides)
        r0, c0 = draw(st.integers(0, h - 1)), draw(st.integers(0, w - 1))
        r1, c1 = draw(st.integers(r0 + 1, h)), draw(st.integers(c0 + 1, w))
        seed = draw(st.integers(0, 2**32 - 1))
        rng = np.random.default_rng(seed)
        mask = np.zeros((h, w), bool)
        mask[r0:r1, c0:c1] = rng.random((r1 - r0, c1 - c0)) < draw(st.floats(p_true, 1.0))
        return mask

    return build()


@given(hnp.arrays(np.int8, st.tuples(sides, sides), elements=st.sampled_from([-1, 0, 1])),
       st.floats(0.0, 6.0))
def test_inflate_equals_the_whole_grid_distance_transform(data, radius):
    free = data == 0
    if free.any() and not free.all():
        expected = ndimage.distance_transform_edt(free) > radius
    else:
        expected = free.copy()
    assert np.array_equal(inflate(data, radius), expected)


@given(sparse_masks(), st.floats(0.5, 7.0))
def test_dilation_inside_the_box_equals_the_whole_grid_dilation(mask, radius_cells):
    fp = _disk(radius_cells)
    half = fp.shape[0] // 2
    out = np.zeros(mask.shape, bool)
    box = support_box(mask, half)
    out[box] = ndimage.binary_dilation(mask[box], structure=fp)
    assert np.array_equal(out, ndimage.binary_dilation(mask, structure=fp))


@given(sparse_masks(), st.floats(0.5, 7.0), st.integers(0, 2**32 - 1))
def test_maximum_filter_inside_the_box_equals_the_whole_grid_filter(mask, radius_cells, seed):
    values = np.where(mask, np.random.default_rng(seed).uniform(-1.0, 5.0, mask.shape), 0.0)
    fp = _disk(radius_cells)
    half = fp.shape[0] // 2
    out = np.zeros(values.shape)
    box = support_box(values != 0.0, half)
    out[box] = ndimage.maximum_filter(values[box], footprint=fp, mode="constant", cval=0.0)
    expected = ndimage.maximum_filter(values, footprint=fp, mode="constant", cval=0.0)
    assert np.array_equal(out, expected)


@given(sparse_masks(), st.integers(0, 5))
def test_support_box_is_the_grown_bounding_box(mask, pad):
    """Brute force: the box holds every True cell, and every cell of it lies within ``pad``
    rows and columns of the True cells' extent."""
    rows, cols = support_box(mask, pad)
    rr, cc = np.nonzero(mask)
    if rr.size == 0:
        assert rows == slice(0, 0) and cols == slice(0, 0)
        return
    assert rows.start == max(rr.min() - pad, 0) and rows.stop == min(rr.max() + pad + 1, mask.shape[0])
    assert cols.start == max(cc.min() - pad, 0) and cols.stop == min(cc.max() + pad + 1, mask.shape[1])


@given(sparse_masks(), st.integers(1, 5), st.integers(0, 2**32 - 1), st.sampled_from([0.05, 0.1]))
def test_projection_onto_the_planning_grid_equals_the_whole_grid_projection(mask, factor, seed, res):
    """SearchAgent._project (box-restricted, block-aligned) against the whole-grid form:
    dilate the targets and max-filter the reward over the whole mapping grid, then
    coarsen both by blocks."""
    from types import SimpleNamespace

    from semsearch.agent import SearchAgent
    from semsearch.planning.mdp import coarsen_mask, coarsen_values
    from semsearch.prior import SemanticPrior

    rng = np.random.default_rng(seed)
    reward = np.where(ndimage.binary_dilation(mask, iterations=2), rng.uniform(0.0, 3.0, mask.shape), 0.0)
    hc, wc = -(-mask.shape[0] // factor), -(-mask.shape[1] // factor)
    free = rng.random((hc, wc)) < 0.7
    agent = SearchAgent("Television", ["Television", "Sofa"], prior=SemanticPrior.uniform())
    goal = SimpleNamespace(target_mask=mask, reward=reward)
    reward_c, term_c = agent._project(goal, factor, free, res)

    fp = _disk(agent.config.reach / res)
    term = ndimage.binary_dilation(mask, structure=fp)
    full = ndimage.maximum_filter(reward, footprint=fp, mode="constant", cval=0.0)
    assert np.array_equal(term_c, coarsen_mask(term, factor, rule="any")[:hc, :wc] & free)
    assert np.array_equal(reward_c, coarsen_values(full, factor, how="max")[:hc, :wc])
