"""Compiled polygon kernels and the C-space build: convex hulls, Minkowski sums, the scanline rasteriser.

:func:`build_cspace_layers` fills the lattice's bits (see :mod:`planlab.core.lattice`)
for a range of θ-layers: each convex C-obstacle piece is rasterised by scanline, one
interval per row, never a voxel tested against a polygon; :func:`close_edges` then
marks every edge that touches a blocked voxel or leaves the grid.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .lattice import EDGE_T, EDGE_X, EDGE_Y, VOXEL


@njit(cache=True)
def _cross(ox, oy, ax, ay, bx, by):
    return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox)


@njit(cache=True)
def convex_hull(points):
    """Andrew's monotone chain; CCW hull without collinear points, ``(h, 2)``."""
    n = points.shape[0]
    if n <= 2:
        return points.copy()
    by_y = np.argsort(points[:, 1], kind="mergesort")
    order = by_y[np.argsort(points[by_y, 0], kind="mergesort")]
    p = points[order]
    hull = np.empty((2 * n, 2))
    h = 0
    for idx in range(n):
        while h >= 2 and _cross(hull[h - 2, 0], hull[h - 2, 1], hull[h - 1, 0], hull[h - 1, 1], p[idx, 0], p[idx, 1]) <= 0:
            h -= 1
        hull[h, 0] = p[idx, 0]
        hull[h, 1] = p[idx, 1]
        h += 1
    lower = h + 1
    for idx in range(n - 2, -1, -1):
        while h >= lower and _cross(hull[h - 2, 0], hull[h - 2, 1], hull[h - 1, 0], hull[h - 1, 1], p[idx, 0], p[idx, 1]) <= 0:
            h -= 1
        hull[h, 0] = p[idx, 0]
        hull[h, 1] = p[idx, 1]
        h += 1
    return hull[: max(h - 1, 1)].copy()


@njit(cache=True)
def minkowski_sum(a, b):
    """Minkowski sum of two convex point sets as the convex hull of all pair sums."""
    out = np.empty((a.shape[0] * b.shape[0], 2))
    n = 0
    for i in range(a.shape[0]):
        for j in range(b.shape[0]):
            out[n, 0] = a[i, 0] + b[j, 0]
            out[n, 1] = a[i, 1] + b[j, 1]
            n += 1
    return convex_hull(out)


@njit(cache=True)
def _lowest(poly):
    """Index of the lowest vertex (then the leftmost)."""
    best = 0
    for v in range(1, poly.shape[0]):
        if poly[v, 1] < poly[best, 1] or (poly[v, 1] == poly[best, 1] and poly[v, 0] < poly[best, 0]):
            best = v
    return best


@njit(cache=True)
def minkowski_merge(a, b):
    """Minkowski sum of two convex CCW polygons by merging their edges by angle, O(n + m).

    Same set as :func:`minkowski_sum` (the hull of all pair sums); the output may keep
    collinear vertices, which the rasteriser does not mind.
    """
    n = a.shape[0]
    m = b.shape[0]
    if n == 1 or m == 1:
        base = b if n == 1 else a
        shift = a[0] if n == 1 else b[0]
        out = base.copy()
        for v in range(out.shape[0]):
            out[v, 0] += shift[0]
            out[v, 1] += shift[1]
        return out
    ia = _lowest(a)
    ib = _lowest(b)
    out = np.empty((n + m, 2))
    i = 0
    j = 0
    k = 0
    while (i < n or j < m) and k < n + m:
        pa = (ia + i) % n
        pb = (ib + j) % m
        out[k, 0] = a[pa, 0] + b[pb, 0]
        out[k, 1] = a[pa, 1] + b[pb, 1]
        k += 1
        na = (pa + 1) % n
        nb = (pb + 1) % m
        cross = (a[na, 0] - a[pa, 0]) * (b[nb, 1] - b[pb, 1]) - (a[na, 1] - a[pa, 1]) * (b[nb, 0] - b[pb, 0])
        if j >= m or (i < n and cross > 0):
            i += 1
        elif i >= n or cross < 0:
            j += 1
        else:
            i += 1
            j += 1
    return out[:k].copy()


@njit(cache=True)
def _rotated_reflected(points, c, s):
    """-(R(θ) p) for every point p."""
    out = np.empty_like(points)
    for i in range(points.shape[0]):
        out[i, 0] = -(c * points[i, 0] - s * points[i, 1])
        out[i, 1] = -(s * points[i, 0] + c * points[i, 1])
    return out


@njit(cache=True, inline="always")
def _sample_range(lo, hi, origin, res, n):
    """Indices of the samples ``origin + i*res`` (0 <= i < n) in ``[lo, hi]``, widened by a relative 1e-9."""
    eps = 1e-9 * (res + abs(lo) + abs(hi))
    first = int(np.ceil((lo - eps - origin) / res))
    last = int(np.floor((hi + eps - origin) / res))
    return max(first, 0), min(last, n - 1)


@njit(cache=True)
def raster_convex(poly, sx0, sy0, res, nx, ny, out, bit):
    """Set ``bit`` in ``out[j, i]`` for every sample point inside the closed convex ``poly``.

    Sample ``(i, j)`` is at ``(sx0 + i*res, sy0 + j*res)``.  One interval per row
    (scanline), widened by a relative 1e-9 so that the grid stays conservative.
    Returns the number of rows intersected (the "polygon tests" this method makes).
    """
    m = poly.shape[0]
    ymin = poly[0, 1]
    ymax = poly[0, 1]
    for v in range(m):
        ymin = min(ymin, poly[v, 1])
        ymax = max(ymax, poly[v, 1])
    eps = 1e-9 * (res + abs(ymin) + abs(ymax))
    j0, j1 = _sample_range(ymin, ymax, sy0, res, ny)
    rows = 0
    for j in range(j0, j1 + 1):
        y = sy0 + j * res
        xl = np.inf
        xr = -np.inf
        for v in range(m):
            ax = poly[v, 0]
            ay = poly[v, 1]
            w = v + 1 if v + 1 < m else 0
            bx = poly[w, 0]
            by = poly[w, 1]
            if min(ay, by) - eps <= y <= max(ay, by) + eps:
                if abs(by - ay) <= eps:
                    xl = min(xl, ax, bx)
                    xr = max(xr, ax, bx)
                else:
                    t = min(max((y - ay) / (by - ay), 0.0), 1.0)
                    x = ax + t * (bx - ax)
                    xl = min(xl, x)
                    xr = max(xr, x)
        if xl > xr:
            continue
        rows += 1
        i0, i1 = _sample_range(xl, xr, sx0, res, nx)
        for i in range(i0, i1 + 1):
            out[j, i] |= bit
    return rows


@njit(cache=True)
def raster_convex_edges(poly, sx0, sy0, res, nx, ny, out, bit, xl, xr):
    """:func:`raster_convex` walking each edge over its own rows: O(edges + rows), not O(edges x rows).

    Every row's interval is the min/max of the very values :func:`raster_convex`
    computes (the same test of the row against each edge, the same expression for the
    crossing), so it sets the same bits and returns the same count.  ``xl``, ``xr``:
    scratch of at least ``ny`` floats.
    """
    m = poly.shape[0]
    ymin = poly[0, 1]
    ymax = poly[0, 1]
    for v in range(m):
        ymin = min(ymin, poly[v, 1])
        ymax = max(ymax, poly[v, 1])
    eps = 1e-9 * (res + abs(ymin) + abs(ymax))
    j0, j1 = _sample_range(ymin, ymax, sy0, res, ny)
    if j1 < j0:
        return 0
    inv_res = 1.0 / res
    for j in range(j0, j1 + 1):
        xl[j] = np.inf
        xr[j] = -np.inf
    for v in range(m):
        ax = poly[v, 0]
        ay = poly[v, 1]
        w = v + 1 if v + 1 < m else 0
        bx = poly[w, 0]
        by = poly[w, 1]
        lo = min(ay, by) - eps
        hi = max(ay, by) + eps
        # candidate rows, two wider each side (int() truncates, floor(x) >= int(x) - 1); the exact test decides
        e0 = max(int((lo - sy0) * inv_res) - 2, j0)
        e1 = min(int((hi - sy0) * inv_res) + 2, j1)
        flat = abs(by - ay) <= eps
        for j in range(e0, e1 + 1):
            y = sy0 + j * res
            if lo <= y <= hi:
                if flat:
                    xl[j] = min(xl[j], ax, bx)
                    xr[j] = max(xr[j], ax, bx)
                else:
                    t = min(max((y - ay) / (by - ay), 0.0), 1.0)
                    x = ax + t * (bx - ax)
                    xl[j] = min(xl[j], x)
                    xr[j] = max(xr[j], x)
    rows = 0
    for j in range(j0, j1 + 1):
        if xl[j] > xr[j]:
            continue
        rows += 1
        i0, i1 = _sample_range(xl[j], xr[j], sx0, res, nx)
        for i in range(i0, i1 + 1):
            out[j, i] |= bit
    return rows


@njit(cache=True)
def _mark_bbox(poly, sx0, sy0, res, nx, ny, mask):
    xmin = poly[:, 0].min()
    xmax = poly[:, 0].max()
    ymin = poly[:, 1].min()
    ymax = poly[:, 1].max()
    i0 = max(int(np.ceil((xmin - sx0) / res)), 0)
    i1 = min(int(np.floor((xmax - sx0) / res)), nx - 1)
    j0 = max(int(np.ceil((ymin - sy0) / res)), 0)
    j1 = min(int(np.floor((ymax - sy0) / res)), ny - 1)
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            mask[j, i] = True


@njit(cache=True)
def _footprint_term(fp_pts, fp_off, f, c, s, disc, seg):
    """-(R(θ) F_f) ⊕ disc ⊕ seg: the offset set an obstacle is grown by."""
    piece = _rotated_reflected(fp_pts[fp_off[f] : fp_off[f + 1]], c, s)
    return minkowski_sum(minkowski_sum(piece, disc), seg)


@njit(cache=True)
def _allowed_range(fp_pts, fp_off, c, s, disc, bounds):
    """Reference-point box in which the grown footprint at θ stays inside ``bounds``."""
    lo_x = bounds[0]
    hi_x = bounds[2]
    lo_y = bounds[1]
    hi_y = bounds[3]
    dmin_x = disc[:, 0].min()
    dmax_x = disc[:, 0].max()
    dmin_y = disc[:, 1].min()
    dmax_y = disc[:, 1].max()
    for v in range(fp_off[-1]):
        x = c * fp_pts[v, 0] - s * fp_pts[v, 1]
        y = s * fp_pts[v, 0] + c * fp_pts[v, 1]
        lo_x = max(lo_x, bounds[0] - (x + dmin_x))
        hi_x = min(hi_x, bounds[2] - (x + dmax_x))
        lo_y = max(lo_y, bounds[1] - (y + dmin_y))
        hi_y = min(hi_y, bounds[3] - (y + dmax_y))
    return lo_x, hi_x, lo_y, hi_y


#: Relative slack of the bounds test: a footprint that touches a wall to within rounding
#: (e.g. 1.25 - 0.9 - 0.35 at a wall at 0) is blocked, never let through by the last bit.
BOUNDS_SLACK = 1e-9


@njit(cache=True)
def _mark_outside(lo_x, hi_x, lo_y, hi_y, x0, y0, res, nx, ny, out, bit):
    tol = BOUNDS_SLACK * (abs(x0) + abs(y0) + (nx + ny) * res)
    for j in range(ny):
        y = y0 + (j + 0.5) * res
        for i in range(nx):
            x = x0 + (i + 0.5) * res
            if x < lo_x + tol or x > hi_x - tol or y < lo_y + tol or y > hi_y - tol:
                out[j, i] |= bit


@njit(cache=True)
def build_cspace_layers(bits, obs_pts, obs_off, fp_pts, fp_off, disc, disc_rot, bounds, res, k0, k1, exact, stats):
    """Rasterise layers ``k0 .. k1-1`` of the C-space bits (see module doc) into ``bits``.

    Obstacles and footprint come as convex pieces (points, offsets).  ``disc`` is the
    polygon standing for the margin's disc, ``disc_rot`` the one for margin + the
    rotation sweep allowance.  With ``exact`` False only voxel centres are tested (the
    paper's method).  :func:`close_edges` must run once all layers are done.
    Returns ``(rows_tested, cells_in_some_bbox)``.
    """
    nt, ny, nx = bits.shape
    x0 = bounds[0]
    y0 = bounds[1]
    h = 0.5 * res
    point = np.zeros((1, 2))
    seg_x = np.array([[-h, 0.0], [h, 0.0]])
    seg_y = np.array([[0.0, -h], [0.0, h]])
    n_obs = obs_off.shape[0] - 1
    n_fp = fp_off.shape[0] - 1
    rows = 0
    in_bbox = 0
    mask = np.zeros((ny, nx), dtype=np.bool_)
    step = 2.0 * np.pi / nt
    for k in range(k0, k1):
        layer = bits[k]
        c = np.cos(k * step)
        s = np.sin(k * step)
        cm = np.cos((k + 0.5) * step)
        sm = np.sin((k + 0.5) * step)
        kinds = 4 if exact else 1
        for kind in range(kinds):
            if kind == 0:
                cc, ss, dd, seg, sx, sy, bit = c, s, disc, point, 0.0, 0.0, VOXEL
            elif kind == 1:
                cc, ss, dd, seg, sx, sy, bit = c, s, disc, seg_x, h, 0.0, EDGE_X
            elif kind == 2:
                cc, ss, dd, seg, sx, sy, bit = c, s, disc, seg_y, 0.0, h, EDGE_Y
            else:
                cc, ss, dd, seg, sx, sy, bit = cm, sm, disc_rot, point, 0.0, 0.0, EDGE_T
            if kind == 3 and nt == 1:
                break
            for f in range(n_fp):
                term = _footprint_term(fp_pts, fp_off, f, cc, ss, dd, seg)
                for o in range(n_obs):
                    grown = minkowski_merge(obs_pts[obs_off[o] : obs_off[o + 1]], term)
                    rows += raster_convex(grown, x0 + h + sx, y0 + h + sy, res, nx, ny, layer, bit)
                    if stats and kind == 0:
                        _mark_bbox(grown, x0 + h, y0 + h, res, nx, ny, mask)
        lo_x, hi_x, lo_y, hi_y = _allowed_range(fp_pts, fp_off, c, s, disc, bounds)
        _mark_outside(lo_x, hi_x, lo_y, hi_y, x0, y0, res, nx, ny, layer, VOXEL)
        if exact and nt > 1:
            lo_x, hi_x, lo_y, hi_y = _allowed_range(fp_pts, fp_off, cm, sm, disc_rot, bounds)
            _mark_outside(lo_x, hi_x, lo_y, hi_y, x0, y0, res, nx, ny, layer, EDGE_T)
        if stats:
            for j in range(ny):
                for i in range(nx):
                    if mask[j, i]:
                        in_bbox += 1
                        mask[j, i] = False
    return rows, in_bbox


@njit(cache=True)
def minkowski_merge_into(a, b, out):
    """:func:`minkowski_merge` written into the scratch ``out`` (at least ``n + m`` rows); returns the vertex count.

    The same arithmetic in the same order as :func:`minkowski_merge`, so the same
    vertices bit for bit, without allocating (the parallel build calls it ~10^6 times).
    """
    n = a.shape[0]
    m = b.shape[0]
    if n == 1 or m == 1:
        if n == 1:
            for v in range(m):
                out[v, 0] = b[v, 0] + a[0, 0]
                out[v, 1] = b[v, 1] + a[0, 1]
            return m
        for v in range(n):
            out[v, 0] = a[v, 0] + b[0, 0]
            out[v, 1] = a[v, 1] + b[0, 1]
        return n
    pa = _lowest(a)
    pb = _lowest(b)
    i = 0
    j = 0
    k = 0
    while (i < n or j < m) and k < n + m:
        out[k, 0] = a[pa, 0] + b[pb, 0]
        out[k, 1] = a[pa, 1] + b[pb, 1]
        k += 1
        na = pa + 1 if pa + 1 < n else 0
        nb = pb + 1 if pb + 1 < m else 0
        cross = (a[na, 0] - a[pa, 0]) * (b[nb, 1] - b[pb, 1]) - (a[na, 1] - a[pa, 1]) * (b[nb, 0] - b[pb, 0])
        if j >= m or (i < n and cross > 0):
            i += 1
            pa = na
        elif i >= n or cross < 0:
            j += 1
            pb = nb
        else:
            i += 1
            j += 1
            pa = na
            pb = nb
    return k


@njit(cache=True)
def piece_boxes(pts, off):
    """``(xmin, ymin, xmax, ymax)`` of every packed convex piece."""
    n = off.shape[0] - 1
    out = np.empty((n, 4))
    for o in range(n):
        a = off[o]
        b = off[o + 1]
        out[o, 0] = pts[a:b, 0].min()
        out[o, 1] = pts[a:b, 1].min()
        out[o, 2] = pts[a:b, 0].max()
        out[o, 3] = pts[a:b, 1].max()
    return out


@njit(cache=True)
def _build_layer(bits, k, obs_pts, obs_off, boxes, fp_pts, fp_off, disc, disc_rot, bounds, res, exact, stats, cull):
    """One θ-layer of :func:`build_cspace_layers`, with private scratch; returns ``(rows, in_bbox)``.

    The same polygons, rasterised in the same order, as the serial kernel (so the same
    bits); with ``cull`` a piece is skipped when its grown bounding box lies a whole cell
    or more beyond the sample rows (or, without ``stats``, the sample columns): such a
    piece sets no bit and intersects no row.
    """
    nt, ny, nx = bits.shape
    x0 = bounds[0]
    y0 = bounds[1]
    h = 0.5 * res
    point = np.zeros((1, 2))
    seg_x = np.array([[-h, 0.0], [h, 0.0]])
    seg_y = np.array([[0.0, -h], [0.0, h]])
    n_obs = obs_off.shape[0] - 1
    n_fp = fp_off.shape[0] - 1
    longest = 1
    for o in range(n_obs):
        longest = max(longest, obs_off[o + 1] - obs_off[o])
    rows = 0
    in_bbox = 0
    mask = np.zeros((ny if stats else 1, nx if stats else 1), dtype=np.bool_)
    xl = np.empty(ny)
    xr = np.empty(ny)
    step = 2.0 * np.pi / nt
    layer = bits[k]
    c = np.cos(k * step)
    s = np.sin(k * step)
    cm = np.cos((k + 0.5) * step)
    sm = np.sin((k + 0.5) * step)
    kinds = 4 if exact else 1
    for kind in range(kinds):
        if kind == 0:
            cc, ss, dd, seg, sx, sy, bit = c, s, disc, point, 0.0, 0.0, VOXEL
        elif kind == 1:
            cc, ss, dd, seg, sx, sy, bit = c, s, disc, seg_x, h, 0.0, EDGE_X
        elif kind == 2:
            cc, ss, dd, seg, sx, sy, bit = c, s, disc, seg_y, 0.0, h, EDGE_Y
        else:
            cc, ss, dd, seg, sx, sy, bit = cm, sm, disc_rot, point, 0.0, 0.0, EDGE_T
        if kind == 3 and nt == 1:
            break
        sx0 = x0 + h + sx
        sy0 = y0 + h + sy
        for f in range(n_fp):
            term = _footprint_term(fp_pts, fp_off, f, cc, ss, dd, seg)
            scratch = np.empty((longest + term.shape[0], 2))
            txmin = term[:, 0].min()
            txmax = term[:, 0].max()
            tymin = term[:, 1].min()
            tymax = term[:, 1].max()
            for o in range(n_obs):
                if cull:
                    if boxes[o, 3] + tymax < sy0 - res or boxes[o, 1] + tymin > sy0 + ny * res:
                        continue
                    if not stats and (boxes[o, 2] + txmax < sx0 - res or boxes[o, 0] + txmin > sx0 + nx * res):
                        continue
                npts = minkowski_merge_into(obs_pts[obs_off[o] : obs_off[o + 1]], term, scratch)
                grown = scratch[:npts]
                rows += raster_convex_edges(grown, sx0, sy0, res, nx, ny, layer, bit, xl, xr)
                if stats and kind == 0:
                    _mark_bbox(grown, x0 + h, y0 + h, res, nx, ny, mask)
    lo_x, hi_x, lo_y, hi_y = _allowed_range(fp_pts, fp_off, c, s, disc, bounds)
    _mark_outside(lo_x, hi_x, lo_y, hi_y, x0, y0, res, nx, ny, layer, VOXEL)
    if exact and nt > 1:
        lo_x, hi_x, lo_y, hi_y = _allowed_range(fp_pts, fp_off, cm, sm, disc_rot, bounds)
        _mark_outside(lo_x, hi_x, lo_y, hi_y, x0, y0, res, nx, ny, layer, EDGE_T)
    if stats:
        for j in range(ny):
            for i in range(nx):
                if mask[j, i]:
                    in_bbox += 1
    return rows, in_bbox


@njit(cache=True, parallel=True)
def build_cspace_layers_parallel(bits, obs_pts, obs_off, fp_pts, fp_off, disc, disc_rot, bounds, res, k0, k1, exact,
                                 stats, cull):
    """:func:`build_cspace_layers` with the layers spread over threads (numba ``prange``).

    Layers are independent: each thread writes only ``bits[k]`` of its own layers and
    keeps its own scratch and bounding-box mask, so the bits are those of the serial
    kernel, whatever the thread count.
    """
    count = k1 - k0
    rows = np.zeros(max(count, 0), dtype=np.int64)
    in_bbox = np.zeros(max(count, 0), dtype=np.int64)
    boxes = piece_boxes(obs_pts, obs_off)
    for idx in prange(count):
        r, b = _build_layer(bits, k0 + idx, obs_pts, obs_off, boxes, fp_pts, fp_off, disc, disc_rot, bounds, res,
                            exact, stats, cull)
        rows[idx] = r
        in_bbox[idx] = b
    return rows.sum(), in_bbox.sum()


@njit(cache=True)
def close_edges(bits):
    """An edge is blocked when either end is, or when it leaves the grid (with ``exact`` off,
    this alone decides the edges: free when both ends are)."""
    nt, ny, nx = bits.shape
    for k in range(nt):
        kn = k + 1 if k + 1 < nt else 0
        for j in range(ny):
            for i in range(nx):
                v = bits[k, j, i]
                blocked = v & VOXEL
                if blocked or i == nx - 1 or (bits[k, j, i + 1] & VOXEL):
                    v |= EDGE_X
                if blocked or j == ny - 1 or (bits[k, j + 1, i] & VOXEL):
                    v |= EDGE_Y
                if blocked or nt == 1 or (bits[kn, j, i] & VOXEL):
                    v |= EDGE_T
                bits[k, j, i] = v
