"""Numba kernels of the mapping layer (STYLE.md section 5).

Pure functions over arrays: no validation, no globals, no closures; the wrappers in
:mod:`semsearch.mapping.raycast` check the arguments, convert them and allocate ``out``.
All geometry here is in the *grid frame*: ``(u, v)`` [m] from the lower-left corner of
cell (0, 0) along the grid's columns and rows, so that cell ``(row, col)`` covers
``[col*res, (col+1)*res) x [row*res, (row+1)*res)``.

Grid values: -1 unknown, 0 free, 1 occupied. Off the grid counts as unknown.

Ray traversal is the exact grid walk of Amanatides and Woo, "A Fast Voxel Traversal
Algorithm for Ray Tracing" (Eurographics 1987): every cell the ray passes through is
visited once, in order, with the distance at which the ray enters it.
"""

from __future__ import annotations

import math

import numpy as np

from semsearch._jit import njit

# ----------------------------------------------------------------------------- helpers


@njit
def _clip_to_box(u0, v0, du, dv, t_lo, t_hi, gw, gh):
    """Clip the ray ``(u0, v0) + t (du, dv)``, t in [t_lo, t_hi], to [0, gw] x [0, gh].

    Returns ``(t0, t1, ok)``: the parameter interval inside the box, ``ok`` False when
    the ray spends no positive length in it within [t_lo, t_hi] (the box is half-open,
    like the cells: a point on its top or right edge is off the grid).
    """
    t0 = t_lo
    t1 = t_hi
    if du != 0.0:
        ta = (0.0 - u0) / du
        tb = (gw - u0) / du
        if ta > tb:
            ta, tb = tb, ta
        t0 = max(t0, ta)
        t1 = min(t1, tb)
    elif u0 < 0.0 or u0 >= gw:
        return t0, t1, False
    if dv != 0.0:
        ta = (0.0 - v0) / dv
        tb = (gh - v0) / dv
        if ta > tb:
            ta, tb = tb, ta
        t0 = max(t0, ta)
        t1 = min(t1, tb)
    elif v0 < 0.0 or v0 >= gh:
        return t0, t1, False
    return t0, t1, t0 < t1


@njit
def _inside(u, v, gw, gh):
    """True when the grid-frame point lies on the grid (half-open, like the cells)."""
    return 0.0 <= u < gw and 0.0 <= v < gh


@njit
def _start_cell(u0, v0, du, dv, t0, res, h, w):
    """Cell (row, col) containing the ray point at parameter ``t0`` (clamped onto the grid)."""
    col = math.floor((u0 + t0 * du) / res)
    row = math.floor((v0 + t0 * dv) / res)
    col = min(max(col, 0), w - 1)
    row = min(max(row, 0), h - 1)
    return row, col


#: Direction components smaller than this are taken as 0: such a ray crosses no cell
#: boundary within any real range (1e-12 rad over 1 km is 1 nm), and the world coordinates
#: of its points round as if it were axis-parallel.
_TINY_DIRECTION = 1e-12


@njit
def _snap_direction(du, dv):
    """(du, dv) with components below :data:`_TINY_DIRECTION` in magnitude set to 0."""
    if abs(du) < _TINY_DIRECTION:
        du = 0.0
    if abs(dv) < _TINY_DIRECTION:
        dv = 0.0
    return du, dv


@njit
def _axis_setup(p0, d, idx, res):
    """DDA setup on one axis: (step, t of the first boundary crossing, t between crossings)."""
    if d > 0.0:
        return 1, ((idx + 1) * res - p0) / d, res / d
    if d < 0.0:
        return -1, (idx * res - p0) / d, -res / d
    return 0, np.inf, np.inf


@njit
def _dda_step(row, col, step_r, step_c, tmax_u, tmax_v, tdelta_u, tdelta_v):
    """One Amanatides-Woo step: ``(row, col, t, tmax_u, tmax_v)`` after crossing into the
    next cell, ``t`` the distance at which the ray enters it."""
    if tmax_u < tmax_v:
        return row, col + step_c, tmax_u, tmax_u + tdelta_u, tmax_v
    return row + step_r, col, tmax_v, tmax_u, tmax_v + tdelta_v


@njit
def _in_rects(uc, vc, rects, lo, hi):
    """True when the point (uc, vc) lies in one of ``rects[lo:hi]``.

    A rectangle row is (cu, cv, half_u, half_v, cos(yaw), sin(yaw)), grid frame.
    """
    for k in range(lo, hi):
        du = uc - rects[k, 0]
        dv = vc - rects[k, 1]
        a = rects[k, 4] * du + rects[k, 5] * dv
        b = -rects[k, 5] * du + rects[k, 4] * dv
        if abs(a) <= rects[k, 2] and abs(b) <= rects[k, 3]:
            return True
    return False


# ----------------------------------------------------------------------------- ray casting


@njit
def ray_range(data, u0, v0, du, dv, res, max_range, stop_unknown):
    """Distance [m] along the unit direction (du, dv) to the first blocking cell, or max_range.

    A cell blocks when it is occupied, or (``stop_unknown``) unknown or off the grid.
    The distance is where the ray enters that cell (0 when the ray starts in it).
    """
    h, w = data.shape
    gw = w * res
    gh = h * res
    t0 = 0.0
    du, dv = _snap_direction(du, dv)
    if not _inside(u0, v0, gw, gh):
        if stop_unknown:
            return 0.0
        t0, _t1, ok = _clip_to_box(u0, v0, du, dv, 0.0, max_range, gw, gh)
        if not ok:
            return max_range
    row, col = _start_cell(u0, v0, du, dv, t0, res, h, w)
    step_c, tmax_u, tdelta_u = _axis_setup(u0, du, col, res)
    step_r, tmax_v, tdelta_v = _axis_setup(v0, dv, row, res)
    t = t0
    while True:
        val = data[row, col]
        if val == 1 or (stop_unknown and val == -1):
            return t
        row, col, t, tmax_u, tmax_v = _dda_step(
            row, col, step_r, step_c, tmax_u, tmax_v, tdelta_u, tdelta_v
        )
        if t > max_range:
            return max_range
        if col < 0 or col >= w or row < 0 or row >= h:
            return t if stop_unknown else max_range


@njit
def cast_rays(data, u0, v0, angles, res, max_range, stop_unknown, out):
    """Ranges [m] of rays from (u0, v0) at grid-frame ``angles`` [rad] into ``out``; returns N."""
    n = angles.shape[0]
    for i in range(n):
        out[i] = ray_range(
            data, u0, v0, math.cos(angles[i]), math.sin(angles[i]), res, max_range, stop_unknown
        )
    return n


@njit
def segment_clear(data, u0, v0, u1, v1, res, block_unknown, rects, lo, hi):
    """True when the segment from (u0, v0) to (u1, v1) crosses no blocking cell.

    The cells the closed segment touches are walked from the first end; a cell blocks
    when it is occupied, or (``block_unknown``) unknown or off the grid. The walk ends,
    clear, at the first cell whose centre lies in one of the see-through rectangles
    ``rects[lo:hi]`` (the target's own footprint: the ray has reached it).
    """
    h, w = data.shape
    gw = w * res
    gh = h * res
    length = math.hypot(u1 - u0, v1 - v0)
    if length == 0.0:
        if not (0.0 <= u0 < gw and 0.0 <= v0 < gh):
            return not block_unknown
        row, col = _start_cell(u0, v0, 0.0, 0.0, 0.0, res, h, w)
        if hi > lo and _in_rects((col + 0.5) * res, (row + 0.5) * res, rects, lo, hi):
            return True
        val = data[row, col]
        return not (val == 1 or (block_unknown and val == -1))
    du, dv = _snap_direction((u1 - u0) / length, (v1 - v0) / length)
    t0 = 0.0
    if not _inside(u0, v0, gw, gh):
        if block_unknown:
            return False
        t0, t1, ok = _clip_to_box(u0, v0, du, dv, 0.0, length, gw, gh)
        if not ok:
            # No interior overlap, but the closed segment may still touch the half-open
            # grid at one point: where it grazes the box (t0 == t1) or at its end.
            for k in range(2):
                if k == 0:  # where it grazes the box
                    if t0 > t1 or t0 > length:
                        continue
                    u = u0 + t0 * du
                    v = v0 + t0 * dv
                else:  # the end itself, not u0 + length * (du, dv): the direction may be
                    u = u1  # snapped to an axis, which moves a grazing end off the grid
                    v = v1
                if _inside(u, v, gw, gh):
                    row, col = _start_cell(u, v, 0.0, 0.0, 0.0, res, h, w)
                    if hi > lo and _in_rects((col + 0.5) * res, (row + 0.5) * res, rects, lo, hi):
                        return True
                    val = data[row, col]
                    if val == 1 or (block_unknown and val == -1):
                        return False
            return True
    row, col = _start_cell(u0, v0, du, dv, t0, res, h, w)
    step_c, tmax_u, tdelta_u = _axis_setup(u0, du, col, res)
    step_r, tmax_v, tdelta_v = _axis_setup(v0, dv, row, res)
    while True:
        if hi > lo and _in_rects((col + 0.5) * res, (row + 0.5) * res, rects, lo, hi):
            return True
        val = data[row, col]
        if val == 1 or (block_unknown and val == -1):
            return False
        row, col, t, tmax_u, tmax_v = _dda_step(
            row, col, step_r, step_c, tmax_u, tmax_v, tdelta_u, tdelta_v
        )
        if t > length:
            return True
        if col < 0 or col >= w or row < 0 or row >= h:
            return not block_unknown  # the rest of the segment lies off the grid


@njit
def segments_clear(data, a_uv, b_uv, res, block_unknown, rects, rect_lo, rect_hi, out):
    """:func:`segment_clear` for N segments; segment i sees through rects[rect_lo[i]:rect_hi[i]]."""
    n = a_uv.shape[0]
    for i in range(n):
        out[i] = segment_clear(
            data, a_uv[i, 0], a_uv[i, 1], b_uv[i, 0], b_uv[i, 1], res, block_unknown,
            rects, rect_lo[i], rect_hi[i],
        )
    return n


# ----------------------------------------------------------------------------- log-odds mapping


@njit
def _mark_beam(mark, u0, v0, du, dv, res, r, hit, apply, logodds, l_free, l_occ, l_min, l_max):
    """Walk one beam to range r. ``apply`` False: record the cells in ``mark`` (1 free,
    2 occupied, occupied wins). ``apply`` True: add the recorded update to ``logodds``
    once per cell (clamped to [l_min, l_max]) and clear the mark. Returns the cells
    marked (record) or updated (apply)."""
    h, w = mark.shape
    t0 = 0.0
    if not _inside(u0, v0, w * res, h * res):
        t0, _t1, ok = _clip_to_box(u0, v0, du, dv, 0.0, r, w * res, h * res)
        if not ok:
            return 0
    row, col = _start_cell(u0, v0, du, dv, t0, res, h, w)
    step_c, tmax_u, tdelta_u = _axis_setup(u0, du, col, res)
    step_r, tmax_v, tdelta_v = _axis_setup(v0, dv, row, res)
    count = 0
    while True:
        t_exit = min(tmax_u, tmax_v)
        last = t_exit >= r
        if apply:
            m = mark[row, col]
            if m != 0:
                val = logodds[row, col] + (l_occ if m == 2 else l_free)
                logodds[row, col] = min(max(val, l_min), l_max)
                mark[row, col] = 0
                count += 1
        else:
            code = 2 if (last and hit) else 1
            if code > mark[row, col]:
                mark[row, col] = code
            count += 1
        if last:
            return count
        row, col, _t, tmax_u, tmax_v = _dda_step(
            row, col, step_r, step_c, tmax_u, tmax_v, tdelta_u, tdelta_v
        )
        if col < 0 or col >= w or row < 0 or row >= h:
            return count


@njit
def integrate_scan(logodds, mark, u0, v0, angles, ranges, res, max_range, l_free, l_occ, l_min, l_max):
    """Log-odds update of one range scan from (u0, v0) [m, grid frame] in place.

    Beam i at grid-frame angle ``angles[i]`` [rad] with range ``ranges[i]`` [m]: the
    cells it crosses get ``l_free``, the cell at its end gets ``l_occ`` when
    ``ranges[i] < max_range`` (a hit). Each cell is updated at most once per scan,
    occupied taking precedence over free. ``mark`` is (H, W) int8 scratch, all zero on
    entry and on return. Returns the number of cells updated.
    """
    n = angles.shape[0]
    for i in range(n):
        r = ranges[i]
        if not (r >= 0.0):
            continue
        hit = r < max_range
        _mark_beam(mark, u0, v0, math.cos(angles[i]), math.sin(angles[i]), res, min(r, max_range),
                   hit, False, logodds, l_free, l_occ, l_min, l_max)
    updated = 0
    for i in range(n):
        r = ranges[i]
        if not (r >= 0.0):
            continue
        hit = r < max_range
        updated += _mark_beam(mark, u0, v0, math.cos(angles[i]), math.sin(angles[i]), res, min(r, max_range),
                   hit, True, logodds, l_free, l_occ, l_min, l_max)
    return updated
