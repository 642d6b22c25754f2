"""Compiled (numba) kernels: every per-voxel loop of planlab lives here.

All kernels are compiled with ``cache=True`` so the first-call compile is paid once
per machine; benchmarks warm them up before timing.

The C-space is one ``uint8`` array ``bits[theta, y, x]`` flattened to ``(k*ny + j)*nx + i``:

* ``VOXEL`` (1): the configuration itself is in collision;
* ``EDGE_X`` (2), ``EDGE_Y`` (4), ``EDGE_T`` (8): the move to the +x, +y or +θ
  neighbour (θ wraps) is *not* collision-free.  An edge bit is also set when either
  end is blocked or the neighbour is off the grid, so a search only ever needs to
  test one edge bit per move.

Directions are numbered 0:+x 1:-x 2:+y 3:-y 4:+θ 5:-θ (see ``grid.DIRECTIONS``).
"""

from __future__ import annotations

import threading

import numpy as np
from numba import njit

VOXEL = np.uint8(1)
EDGE_X = np.uint8(2)
EDGE_Y = np.uint8(4)
EDGE_T = np.uint8(8)
UNREACHED = np.int32(-1)

_scratch = threading.local()


def sparse_index(name: str, size: int) -> np.ndarray:
    """A reusable int32 array of ``size`` for the index of a sparse set, this thread's own.

    A sparse set stores ``members[p] = v`` and ``index[v] = p``; ``v`` is a member iff
    ``p < count and members[p] == v``, whatever the rest of ``index`` holds, so the
    index needs no initialising and can be reused from one search to the next as it
    is: a search pays for the states it touches, not for the grid (a fresh array of
    6 n entries costs a page fault for every page first touched).
    """
    pool = _scratch.__dict__.setdefault("pool", {})
    array = pool.get(name)
    if array is None or array.shape[0] < size:
        array = np.empty(size, dtype=np.int32)
        pool[name] = array
    return array[:size]


# --------------------------------------------------------------------------- geometry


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


# --------------------------------------------------------------------------- moves


@njit(cache=True, inline="always")
def _ray_next(w, d, coordinate, bits, nt, nx, plane):
    """One step of a straight ray: the next voxel along ``d`` over a free edge, or -1.

    ``coordinate`` is w's index along the ray's axis (i, j or k), tracked by the caller
    so that no division is needed.
    """
    if d == 0:
        return w + 1 if not (bits[w] & EDGE_X) else -1
    if d == 1:
        return w - 1 if coordinate > 0 and not (bits[w - 1] & EDGE_X) else -1
    if d == 2:
        return w + nx if not (bits[w] & EDGE_Y) else -1
    if d == 3:
        return w - nx if coordinate > 0 and not (bits[w - nx] & EDGE_Y) else -1
    if d == 4:
        if bits[w] & EDGE_T:
            return -1
        return w + plane if coordinate + 1 < nt else w - coordinate * plane
    down = w - plane if coordinate > 0 else w + (nt - 1) * plane
    return down if not (bits[down] & EDGE_T) else -1


@njit(cache=True, inline="always")
def step(flat, bits, d, nt, ny, nx):
    """The neighbour of voxel ``flat`` in direction ``d`` over a free edge, or -1."""
    if d < 2:
        coordinate = flat % nx
    elif d < 4:
        coordinate = (flat // nx) % ny
    else:
        coordinate = flat // (ny * nx)
    return _ray_next(flat, d, coordinate, bits, nt, nx, ny * nx)


@njit(cache=True, inline="always")
def neighbours(flat, bits, nt, ny, nx, out):
    """Fill ``out[d]`` with the neighbour in direction d over a free edge, or -1 (one decode)."""
    plane = ny * nx
    i = flat % nx
    rest = flat // nx
    j = rest % ny
    k = rest // ny
    b = bits[flat]
    out[0] = flat + 1 if not (b & EDGE_X) else -1
    out[1] = flat - 1 if i > 0 and not (bits[flat - 1] & EDGE_X) else -1
    out[2] = flat + nx if not (b & EDGE_Y) else -1
    out[3] = flat - nx if j > 0 and not (bits[flat - nx] & EDGE_Y) else -1
    if nt > 1:
        out[4] = (flat + plane if k + 1 < nt else flat - k * plane) if not (b & EDGE_T) else -1
        down = flat - plane if k > 0 else flat + (nt - 1) * plane
        out[5] = down if not (bits[down] & EDGE_T) else -1
    else:
        out[4] = -1
        out[5] = -1


@njit(cache=True)
def wavefront(bits, goal, nt, ny, nx):
    """Breadth-first distance (moves) from ``goal`` over free edges; -1 where unreachable."""
    n = bits.shape[0]
    plane = ny * nx
    dist = np.full(n, UNREACHED, dtype=np.int32)
    if bits[goal] & VOXEL:
        return dist
    queue = np.empty(n, dtype=np.int32)
    head = 0
    tail = 1
    queue[0] = goal
    dist[goal] = 0
    last_layer = (nt - 1) * plane
    while head < tail:
        cur = queue[head]
        head += 1
        dn = dist[cur] + 1
        b = bits[cur]
        i = cur % nx
        j = (cur // nx) % ny
        layer = cur - cur % plane
        if not (b & EDGE_X) and dist[cur + 1] < 0:
            dist[cur + 1] = dn
            queue[tail] = cur + 1
            tail += 1
        if i > 0 and not (bits[cur - 1] & EDGE_X) and dist[cur - 1] < 0:
            dist[cur - 1] = dn
            queue[tail] = cur - 1
            tail += 1
        if not (b & EDGE_Y) and dist[cur + nx] < 0:
            dist[cur + nx] = dn
            queue[tail] = cur + nx
            tail += 1
        if j > 0 and not (bits[cur - nx] & EDGE_Y) and dist[cur - nx] < 0:
            dist[cur - nx] = dn
            queue[tail] = cur - nx
            tail += 1
        if nt > 1:
            up = cur + plane if layer < last_layer else cur - layer
            if not (b & EDGE_T) and dist[up] < 0:
                dist[up] = dn
                queue[tail] = up
                tail += 1
            down = cur - plane if layer > 0 else cur + last_layer
            if not (bits[down] & EDGE_T) and dist[down] < 0:
                dist[down] = dn
                queue[tail] = down
                tail += 1
    return dist


@njit(cache=True)
def descend(bits, dist, start, nt, ny, nx, order, randomise, seed):
    """Follow the wavefront downhill from ``start`` (WPN; WRN when ``randomise``).

    WPN takes the first decreasing neighbour in ``order``; WRN picks uniformly among
    the decreasing neighbours with numba's generator seeded by ``seed``.
    Returns the voxel sequence.
    """
    if randomise:
        np.random.seed(seed)
    length = dist[start]
    path = np.empty(length + 1, dtype=np.int64)
    path[0] = start
    cur = start
    candidates = np.empty(6, dtype=np.int64)
    for n in range(1, length + 1):
        count = 0
        for o in range(order.shape[0]):
            nb = step(cur, bits, order[o], nt, ny, nx)
            if nb >= 0 and 0 <= dist[nb] < dist[cur]:
                candidates[count] = nb
                count += 1
                if not randomise:
                    break
        if count == 0:
            return path[:n]
        cur = candidates[np.random.randint(count)] if randomise else candidates[0]
        path[n] = cur
    return path


@njit(cache=True)
def reach(bits, dist, cur, d, nt, ny, nx):
    """The reaching measure: how many strictly decreasing free voxels follow ``cur`` along ``d``."""
    count = 0
    while True:
        nb = step(cur, bits, d, nt, ny, nx)
        if nb < 0 or not (0 <= dist[nb] < dist[cur]):
            return count
        count += 1
        cur = nb


@njit(cache=True)
def reach_descent(bits, dist, start, nt, ny, nx, order, privileged, bonus):
    """TCMR, and TCLV when some layer is ``privileged``.

    At each turning point every decreasing direction is scored by its reach; a route
    that runs through a privileged layer has its score multiplied by ``bonus``.  The
    best-scoring route (first in ``order`` on ties) is followed to its end, or, for a
    θ route scored with the bonus, to the first privileged layer it reaches, where
    the measure is taken again.  Returns the voxel sequence.
    """
    plane = ny * nx
    length = dist[start]
    path = np.empty(length + 1, dtype=np.int64)
    path[0] = start
    n = 1
    cur = start
    while dist[cur] > 0:
        best_d = -1
        best_score = -1.0
        best_len = 0
        k = cur // plane
        for o in range(order.shape[0]):
            d = order[o]
            r = reach(bits, dist, cur, d, nt, ny, nx)
            if r == 0:
                continue
            score = float(r)
            run = r
            if d < 4:
                if privileged[k]:
                    score = r * bonus
            else:
                kk = k
                for s in range(1, r + 1):
                    kk = (kk + 1) % nt if d == 4 else (kk - 1 + nt) % nt
                    if privileged[kk]:
                        score = r * bonus
                        run = s
                        break
            if score > best_score:
                best_score = score
                best_d = d
                best_len = run
        if best_d < 0:
            break
        for s in range(best_len):
            cur = step(cur, bits, best_d, nt, ny, nx)
            path[n] = cur
            n += 1
    return path[:n]


@njit(cache=True)
def route_graph(bits, dist, start, nt, ny, nx, order, slot):
    """Algorithm 1 (RG): breadth-first over maximal decreasing straight runs.

    Nodes are turning points; from each node every decreasing direction is followed
    to the end of its strictly decreasing run, which becomes a child node.  The first
    time the goal (distance 0) is reached it is at the smallest depth.
    Returns ``(turning points, direction of the run into each, nodes expanded)``;
    the start's direction is -1.
    """
    n = bits.shape[0]
    # The queue is the set of nodes seen: ``slot[v]`` is v's position in it (``slot``'s
    # contents do not matter: valid iff it points back at v; see :func:`sparse_index`),
    # parent and run direction by position.
    queue = np.empty(n, dtype=np.int64)
    parent = np.empty(n, dtype=np.int32)
    via = np.empty(n, dtype=np.int8)
    head = 0
    tail = 1
    queue[0] = start
    slot[start] = 0
    parent[0] = -1
    via[0] = -1
    goal = 0 if dist[start] == 0 else -1
    expanded = 0
    while head < tail and goal < 0:
        node = queue[head]
        head += 1
        expanded += 1
        for o in range(order.shape[0]):
            d = order[o]
            cur = node
            while True:
                nb = step(cur, bits, d, nt, ny, nx)
                if nb < 0 or not (0 <= dist[nb] < dist[cur]):
                    break
                cur = nb
            if cur != node and _member(slot, queue, tail, cur) < 0:
                slot[cur] = tail
                queue[tail] = cur
                parent[tail] = head - 1
                via[tail] = d
                tail += 1
                if dist[cur] == 0:
                    goal = tail - 1
                    break
    if goal < 0:
        return np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int8), expanded
    count = 1
    p = goal
    while parent[p] >= 0:
        p = parent[p]
        count += 1
    turns = np.empty(count, dtype=np.int64)
    dirs = np.empty(count, dtype=np.int8)
    p = goal
    for idx in range(count - 1, -1, -1):
        turns[idx] = queue[p]
        dirs[idx] = via[p]
        p = parent[p]
    return turns, dirs, expanded


@njit(cache=True)
def expand_runs(turns, dirs, nt, ny, nx):
    """The full voxel sequence of the straight runs ``turns[i-1] -> turns[i]`` along ``dirs[i]``."""
    total = 1
    for idx in range(1, turns.shape[0]):
        cur = turns[idx - 1]
        while cur != turns[idx]:
            cur = _unsafe_step(cur, dirs[idx], nt, ny, nx)
            total += 1
    out = np.empty(total, dtype=np.int64)
    out[0] = turns[0]
    n = 1
    for idx in range(1, turns.shape[0]):
        cur = turns[idx - 1]
        while cur != turns[idx]:
            cur = _unsafe_step(cur, dirs[idx], nt, ny, nx)
            out[n] = cur
            n += 1
    return out


# --------------------------------------------------------------------------- heaps and A*


@njit(cache=True)
def _heap_push(keys, ties, vals, size, key, tie, val):
    if size == keys.shape[0]:
        grow = keys.shape[0] * 2
        nk = np.empty(grow)
        nt_ = np.empty(grow)
        nv = np.empty(grow, dtype=np.int64)
        nk[:size] = keys[:size]
        nt_[:size] = ties[:size]
        nv[:size] = vals[:size]
        keys, ties, vals = nk, nt_, nv
    pos = size
    while pos > 0:
        up = (pos - 1) >> 1
        if keys[up] < key or (keys[up] == key and ties[up] <= tie):
            break
        keys[pos] = keys[up]
        ties[pos] = ties[up]
        vals[pos] = vals[up]
        pos = up
    keys[pos] = key
    ties[pos] = tie
    vals[pos] = val
    return keys, ties, vals, size + 1


@njit(cache=True)
def _heap_pop(keys, ties, vals, size):
    top_val = vals[0]
    size -= 1
    key = keys[size]
    tie = ties[size]
    val = vals[size]
    pos = 0
    while True:
        child = 2 * pos + 1
        if child >= size:
            break
        if child + 1 < size and (keys[child + 1] < keys[child] or (keys[child + 1] == keys[child] and ties[child + 1] < ties[child])):
            child += 1
        if key < keys[child] or (key == keys[child] and tie <= ties[child]):
            break
        keys[pos] = keys[child]
        ties[pos] = ties[child]
        vals[pos] = vals[child]
        pos = child
    if size > 0:
        keys[pos] = key
        ties[pos] = tie
        vals[pos] = val
    return top_val, size


@njit(cache=True)
def _wrap(a, b, n):
    d = abs(a - b)
    return min(d, n - d)


@njit(cache=True, inline="always")
def _astar_h(v, nx, ny, nt, plane, gi, gj, gk, w_move, w_turn, hfield, h_scale):
    h = w_move * (abs(v % nx - gi) + abs((v // nx) % ny - gj)) + w_turn * _wrap(v // plane, gk, nt)
    if hfield.shape[0] > 0:
        h = max(h, h_scale * hfield[v])
    return h


@njit(cache=True)
def astar_distance(bits, start, goal, nt, ny, nx, w_move, w_turn, record, hfield, h_scale, slot):
    """Classical A* over the 6-neighbourhood (A*C).

    Moves cost ``w_move`` per cell in x or y and ``w_turn`` per θ-layer.  The
    heuristic is ``max(w_move*(|Δi|+|Δj|) + w_turn*wrapped|Δk|, h_scale*hfield[v])``:
    with ``hfield`` the goal's wavefront (moves to the goal, -1 where unreachable) and
    ``h_scale = min(w_move, w_turn)`` both terms are consistent, so their maximum is,
    and the cost found is optimal; with unit weights the second term is the exact
    cost-to-go, so only voxels of optimal paths are expanded.  Voxels the wavefront
    marks unreachable are never queued.  An empty ``hfield`` leaves the first term.
    Ties in f prefer the larger g.

    The voxels touched are kept in a sparse set over ``slot`` (``n`` int32 whose
    contents do not matter: see :func:`sparse_index`), so a search that touches few
    voxels costs little whatever the grid's size.
    Returns ``(voxel sequence, cost, expanded, expansion order[:record])``.
    """
    plane = ny * nx
    capacity = 4096
    members = np.empty(capacity, dtype=np.int64)
    g = np.empty(capacity)
    came = np.empty(capacity, dtype=np.int64)  # predecessor voxel
    closed = np.empty(capacity, dtype=np.bool_)
    count = 0
    order = np.empty(max(record, 1), dtype=np.int64)
    gi = goal % nx
    gj = (goal // nx) % ny
    gk = goal // plane
    pruned = hfield.shape[0] > 0
    keys = np.empty(1024)
    ties = np.empty(1024)
    vals = np.empty(1024, dtype=np.int64)
    size = 0
    slot[start] = 0
    members[0] = start
    g[0] = 0.0
    came[0] = start
    closed[0] = False
    count = 1
    h0 = _astar_h(start, nx, ny, nt, plane, gi, gj, gk, w_move, w_turn, hfield, h_scale)
    keys, ties, vals, size = _heap_push(keys, ties, vals, size, h0, 0.0, start)
    expanded = 0
    found = False
    nbs = np.empty(6, dtype=np.int64)
    while size > 0:
        cur, size = _heap_pop(keys, ties, vals, size)
        pc = _member(slot, members, count, cur)
        if closed[pc]:
            continue
        closed[pc] = True
        if expanded < record:
            order[expanded] = cur
        expanded += 1
        if cur == goal:
            found = True
            break
        neighbours(cur, bits, nt, ny, nx, nbs)
        gc = g[pc]
        for d in range(6):
            nb = nbs[d]
            if nb < 0 or (pruned and hfield[nb] < 0):
                continue
            cost = gc + (w_move if d < 4 else w_turn)
            pn = _member(slot, members, count, nb)
            if pn >= 0:
                if closed[pn] or cost >= g[pn]:
                    continue
            else:
                if count == capacity:
                    capacity *= 2
                    members = _grown(members, count, capacity)
                    g = _grown(g, count, capacity)
                    came = _grown(came, count, capacity)
                    closed = _grown(closed, count, capacity)
                pn = count
                slot[nb] = pn
                members[pn] = nb
                closed[pn] = False
                count += 1
            g[pn] = cost
            came[pn] = cur
            h = _astar_h(nb, nx, ny, nt, plane, gi, gj, gk, w_move, w_turn, hfield, h_scale)
            keys, ties, vals, size = _heap_push(keys, ties, vals, size, cost + h, -cost, nb)
    if not found:
        return np.empty(0, dtype=np.int64), np.inf, expanded, order[: min(expanded, record)]
    path_count = 1
    v = goal
    while v != start:
        v = came[_member(slot, members, count, v)]
        path_count += 1
    path = np.empty(path_count, dtype=np.int64)
    v = goal
    for idx in range(path_count - 1, -1, -1):
        path[idx] = v
        v = came[_member(slot, members, count, v)]
    return path, g[_member(slot, members, count, goal)], expanded, order[: min(expanded, record)]


@njit(cache=True)
def _grown(values, count, capacity):
    """``values[:count]`` in a new array of ``capacity`` (the rest uninitialised)."""
    out = np.empty(capacity, dtype=values.dtype)
    out[:count] = values[:count]
    return out


@njit(cache=True)
def link_distance(bits, goal, nt, ny, nx):
    """Fewest straight segments from each voxel to ``goal`` over free edges (-1: unreachable).

    "Minimum-link" distance: the voxels at distance L+1 are those on a free straight
    ray from a voxel at distance L.  Edges are undirected, so the two rays of voxel
    ``u`` along one axis together cover exactly ``u``'s *run* on that axis: the
    maximal chain of voxels joined by free edges along it (along θ the chain may wrap
    from layer nt-1 to 0; a θ column whose nt edges are all free is one cyclic run).
    The search is therefore a plain breadth-first search in which a voxel's
    neighbours are the members of its (up to) three runs.  A run, once scanned, has
    every member at distance <= its scanner's + 1, so it never needs scanning again:
    scanning marks each member with the axis's bit (``scanned``), and a dequeued voxel
    whose run on an axis is marked skips that axis.  Each run is scanned once, each
    voxel labelled once: about 3 n steps in all (each a bit test, a mark and a label
    check), with nothing precomputed and one byte per voxel of scratch.

    Assumes what :func:`close_edges` guarantees of the grid's border: ``EDGE_X`` is
    set on the last column and ``EDGE_Y`` on the last row (a ray never leaves the
    grid); ``EDGE_T`` of layer nt-1 is the wrap-around edge to layer 0 (with nt = 1
    a free one is a loop onto the voxel itself, which links nothing).  Same result as
    :func:`link_distance_rays`, the ray search it replaced (the tests compare them).
    A path from v needs at least ``links[v] - 1`` turns, whatever its first move:
    A*RR prunes with it.
    """
    n = bits.shape[0]
    plane = ny * nx
    links = np.full(n, UNREACHED, dtype=np.int32)
    if bits[goal] & VOXEL:
        return links
    scanned = np.zeros(n, dtype=np.uint8)  # 1: x run scanned, 2: y run, 4: θ run
    queue = np.empty(n, dtype=np.int32)
    queue[0] = goal
    links[goal] = 0
    head = 0
    tail = 1
    while head < tail:
        u = queue[head]
        head += 1
        flags = scanned[u]
        if flags == 7:
            continue
        ln = links[u] + 1
        if not (flags & 1):
            # x run: the row's voxels joined by free EDGE_X, found both ways from u
            row = u - u % nx
            w = u
            while w > row and not (bits[w - 1] & EDGE_X):
                w -= 1
            while True:
                scanned[w] |= 1
                if links[w] == UNREACHED:
                    links[w] = ln
                    queue[tail] = w
                    tail += 1
                if bits[w] & EDGE_X:
                    break
                w += 1
        if not (flags & 2):
            # y run: stride nx, within u's layer
            low = u - u % plane + nx  # the first voxel of the layer's second row
            w = u
            while w >= low and not (bits[w - nx] & EDGE_Y):
                w -= nx
            while True:
                scanned[w] |= 2
                if links[w] == UNREACHED:
                    links[w] = ln
                    queue[tail] = w
                    tail += 1
                if bits[w] & EDGE_Y:
                    break
                w += nx
        if not (flags & 4):
            # θ run: stride plane, wrapping; a full free cycle comes back to its start
            w = u
            while True:
                down = w - plane
                if down < 0:
                    down += n
                if down == u or (bits[down] & EDGE_T):
                    break
                w = down
            first = w  # where the run starts going up (on a full cycle: the voxel above u)
            while True:
                scanned[w] |= 4
                if links[w] == UNREACHED:
                    links[w] = ln
                    queue[tail] = w
                    tail += 1
                if bits[w] & EDGE_T:
                    break
                w += plane
                if w >= n:
                    w -= n
                if w == first:
                    break
    return links


@njit(cache=True)
def link_distance_rays(bits, goal, nt, ny, nx):
    """:func:`link_distance` by rays (the kernel it replaced; kept as the tests' reference).

    A breadth-first search over straight runs ("minimum-link" distance): the voxels
    at distance L+1 are those on a free straight ray from a voxel at distance L.  A
    ray stops at a voxel already at distance <= L (whose own rays cover what lies
    beyond) or at one that a ray of this level in the same direction has crossed, so
    each voxel is crossed at most once per direction: O(6 n).
    """
    n = bits.shape[0]
    plane = ny * nx
    links = np.full(n, UNREACHED, dtype=np.int32)
    if bits[goal] & VOXEL:
        return links
    crossed = np.zeros(n, dtype=np.uint8)  # directions crossed by the rays of the level that labelled the voxel
    frontier = np.empty(n, dtype=np.int32)
    nxt = np.empty(n, dtype=np.int32)
    frontier[0] = goal
    size = 1
    links[goal] = 0
    level = 0
    while size > 0:
        count = 0
        for q in range(size):
            u = frontier[q]
            ui = u % nx
            uj = (u // nx) % ny
            uk = u // plane
            for d in range(6):
                flag = np.uint8(1 << d)
                c = ui if d < 2 else (uj if d < 4 else uk)
                w = _ray_next(u, d, c, bits, nt, nx, plane)
                while w >= 0:
                    if d == 0 or d == 2:
                        c += 1
                    elif d == 1 or d == 3:
                        c -= 1
                    elif d == 4:
                        c = c + 1 if c + 1 < nt else 0
                    else:
                        c = c - 1 if c > 0 else nt - 1
                    lw = links[w]
                    if lw == UNREACHED:
                        links[w] = level + 1
                        nxt[count] = w
                        count += 1
                    elif lw <= level or crossed[w] & flag:
                        break
                    crossed[w] |= flag
                    w = _ray_next(w, d, c, bits, nt, nx, plane)
        frontier, nxt = nxt, frontier
        size = count
        level += 1
    return links


@njit(cache=True, inline="always")
def turns_lower_bound(i, j, k, din, gi, gj, gk):
    """Fewest turns still needed from voxel (i, j, k) entered along ``din`` (consistent).

    Every axis on which the voxel differs from the goal needs a segment of its own;
    the segment under way saves one turn if it runs along such an axis toward the goal
    (either way round for θ).
    """
    differing = (i != gi) + (j != gj) + (k != gk)
    if differing == 0:
        return 0
    toward = (din == 0 and gi > i) or (din == 1 and gi < i) or (din == 2 and gj > j) or (din == 3 and gj < j) or (din >= 4 and k != gk)
    return differing - 1 if toward else differing


@njit(cache=True, inline="always")
def _member(slot, members, count, t):
    """Position of state ``t`` in the sparse set, or -1 (``slot`` may hold garbage)."""
    p = slot[t]
    if 0 <= p < count and members[p] == t:
        return p
    return -1


@njit(cache=True, inline="always")
def _key_of(vslot, vmembers, vkeys, vcount, v, missing):
    """The value stored for ``v`` in a sparse map, or ``missing``."""
    p = vslot[v]
    if 0 <= p < vcount and vmembers[p] == v:
        return vkeys[p]
    return missing


@njit(cache=True)
def astar_turns(bits, start, goal, nt, ny, nx, record, links, slot, vslot):
    """Fewest reconfigurations, then fewest moves (A*RR), by a lexicographic bucket search.

    The state is (voxel, direction of the move that entered it), so the search may
    leave the goal's wavefront basin — move the box away from the goal — when that
    saves turns.  The first move is free.  States are settled level by level
    (level = reconfigurations so far; going straight stays in the level, turning
    moves to the next), and within a level in order of moves (seeds sorted, straight
    extensions in a FIFO, merged), which is Dijkstra's order for the cost
    (turns, moves).  The first goal state settled is therefore optimal.

    ``links`` is :func:`link_distance` from the goal: the optimum is exactly
    ``links[start] - 1`` turns, and a state (v, d) at level L needs at least
    ``max(links[v] - 1, turns_lower_bound(v, d))`` more, so a state whose level plus
    that bound exceeds the optimum cannot lie on an optimal path and is not queued
    (A*'s pruning with an admissible heuristic).  What is left to search is, in
    effect, the (turns, moves)-ordered tie-break among the fewest-turn paths.

    Dominance prunes further: once voxel v is settled at level L0 with m0 moves, a
    state (v, d') at level >= L0 + 1 with >= m0 moves is never needed — turning out of
    the settled state costs the same turn its straight continuation would, with no
    more moves.

    Only the few states touched are stored, in a sparse set over the 6 n state
    indices (``direction * n + voxel``) whose index array is ``slot`` (6 n int32), and
    each voxel's first settled key in one over ``vslot`` (n int32); neither needs
    initialising (see :func:`sparse_index`), so the cost is that of the states
    touched, whatever the grid's size.  A state's (level, moves)
    is packed in one int64 ``level << 32 | moves``, with a settled flag in bit 62.
    Returns ``(voxel sequence, turns, moves, states settled, expansion order[:record])``.
    """
    n = bits.shape[0]
    order = np.empty(max(record, 1), dtype=np.int64)
    if start == goal:
        path = np.empty(1, dtype=np.int64)
        path[0] = start
        return path, 0, 0, 0, order[:0]
    if links[start] < 0:
        return np.empty(0, dtype=np.int64), -1, -1, 0, order[:0]
    bound = links[start] - 1
    settled_bit = np.int64(1) << 62
    low = np.int64(0xFFFFFFFF)
    unseen = settled_bit - 1
    capacity = 4096
    members = np.empty(capacity, dtype=np.int64)
    key = np.empty(capacity, dtype=np.int64)
    came = np.empty(capacity, dtype=np.int8)  # direction of the predecessor state; -1: the start
    count = 0
    # (level, moves) of each voxel's first settled state, in a sparse map like the states'
    vmembers = np.empty(1024, dtype=np.int64)
    vkeys = np.empty(1024, dtype=np.int64)
    vcount = 0
    plane = ny * nx
    gi = goal % nx
    gj = (goal // nx) % ny
    gk = goal // plane
    settled = 0
    nbs = np.empty(6, dtype=np.int64)
    seeds = np.empty(64, dtype=np.int64)  # positions in the sparse set
    n_seeds = 0
    neighbours(start, bits, nt, ny, nx, nbs)
    for d in range(6):
        if nbs[d] >= 0:
            t = d * n + nbs[d]
            slot[t] = count
            members[count] = t
            key[count] = 1
            came[count] = -1
            seeds[n_seeds] = count
            n_seeds += 1
            count += 1
    fifo = np.empty(1024, dtype=np.int64)
    next_seeds = np.empty(1024, dtype=np.int64)
    goal_pos = -1
    level = 0
    while n_seeds > 0 and goal_pos < 0 and level <= bound:
        moves_keys = np.empty(n_seeds, dtype=np.int64)
        for q in range(n_seeds):
            moves_keys[q] = key[seeds[q]] & low
        seeds = seeds[:n_seeds][np.argsort(moves_keys, kind="mergesort")]
        level_key = np.int64(level) << 32
        n_next = 0
        head = 0
        tail = 0
        q = 0
        while q < n_seeds or head < tail:
            if head < tail and (q >= n_seeds or (key[fifo[head]] & low) <= (key[seeds[q]] & low)):
                p = fifo[head]
                head += 1
            else:
                p = seeds[q]
                q += 1
            ks = key[p]
            if ks & settled_bit or (ks >> 32) != level:
                continue
            key[p] = ks | settled_bit
            s = members[p]
            din = s // n
            v = s - din * n
            m0 = ks & low
            vk = _key_of(vslot, vmembers, vkeys, vcount, v, unseen)
            if (vk >> 32) < level and (vk & low) <= m0:
                continue  # dominated by the voxel's earlier state
            if vk == unseen:
                if vcount == vmembers.shape[0]:
                    vmembers = _grown(vmembers, vcount, 2 * vcount)
                    vkeys = _grown(vkeys, vcount, 2 * vcount)
                vslot[v] = vcount
                vmembers[vcount] = v
                vkeys[vcount] = ks
                vcount += 1
            if settled < record:
                order[settled] = v
            settled += 1
            if v == goal:
                goal_pos = p
                break
            m = m0 + 1
            neighbours(v, bits, nt, ny, nx, nbs)
            vi = v % nx
            vj = (v // nx) % ny
            vk_ = v // plane
            for d in range(6):
                nb = nbs[d]
                if nb < 0:
                    continue
                lt = level if d == din else level + 1
                if lt + links[nb] - 1 > bound:
                    continue
                vk = _key_of(vslot, vmembers, vkeys, vcount, nb, unseen)
                if (vk >> 32) < level and (vk & low) <= m:
                    continue  # dominated: the voxel was settled with no more moves at a lower level
                if d != din and (vk >> 32) == level and (vk & low) <= m:
                    continue  # dominated by a state settled in this level
                ni, nj, nk = vi, vj, vk_
                if d == 0:
                    ni += 1
                elif d == 1:
                    ni -= 1
                elif d == 2:
                    nj += 1
                elif d == 3:
                    nj -= 1
                elif d == 4:
                    nk = nk + 1 if nk + 1 < nt else 0
                else:
                    nk = nk - 1 if nk > 0 else nt - 1
                if lt + turns_lower_bound(ni, nj, nk, d, gi, gj, gk) > bound:
                    continue
                candidate = (np.int64(lt) << 32) | m
                t = d * n + nb
                pt = _member(slot, members, count, t)
                if pt >= 0:
                    if key[pt] & settled_bit or candidate >= key[pt]:
                        continue
                else:
                    if count == capacity:
                        capacity *= 2
                        grown_m = np.empty(capacity, dtype=np.int64)
                        grown_k = np.empty(capacity, dtype=np.int64)
                        grown_c = np.empty(capacity, dtype=np.int8)
                        grown_m[:count] = members[:count]
                        grown_k[:count] = key[:count]
                        grown_c[:count] = came[:count]
                        members, key, came = grown_m, grown_k, grown_c
                    pt = count
                    slot[t] = pt
                    members[pt] = t
                    count += 1
                key[pt] = candidate
                came[pt] = din
                if d == din:
                    if tail == fifo.shape[0]:
                        grown = np.empty(2 * tail, dtype=np.int64)
                        grown[:tail] = fifo[:tail]
                        fifo = grown
                    fifo[tail] = pt
                    tail += 1
                else:
                    if n_next == next_seeds.shape[0]:
                        grown = np.empty(2 * n_next, dtype=np.int64)
                        grown[:n_next] = next_seeds[:n_next]
                        next_seeds = grown
                    next_seeds[n_next] = pt
                    n_next += 1
        seeds, next_seeds = next_seeds, seeds
        n_seeds = n_next
        level += 1
    if goal_pos < 0:
        return np.empty(0, dtype=np.int64), -1, -1, settled, order[: min(settled, record)]
    final = key[goal_pos] & ~settled_bit
    turns = int(final >> 32)
    moves = int(final & low)
    path = np.empty(moves + 1, dtype=np.int64)
    p = goal_pos
    for idx in range(moves, 0, -1):
        s = members[p]
        d = s // n
        v = s - d * n
        path[idx] = v
        prev = _unsafe_step(v, d ^ 1, nt, ny, nx)  # the opposite direction: 0<->1, 2<->3, 4<->5
        if came[p] >= 0:
            p = _member(slot, members, count, came[p] * n + prev)
    path[0] = start
    return path, turns, moves, settled, order[: min(settled, record)]


@njit(cache=True)
def _unsafe_step(flat, d, nt, ny, nx):
    """The neighbour in direction ``d`` without checking the edge (for walking back a path)."""
    plane = ny * nx
    k = flat // plane
    if d == 0:
        return flat + 1
    if d == 1:
        return flat - 1
    if d == 2:
        return flat + nx
    if d == 3:
        return flat - nx
    if d == 4:
        return flat + plane if k + 1 < nt else flat - k * plane
    return flat - plane if k > 0 else flat + (nt - 1) * plane


@njit(cache=True)
def directions_of(path, nt, ny, nx):
    """The direction index of each move of a voxel sequence (-1 if two voxels are not neighbours)."""
    plane = ny * nx
    out = np.empty(max(path.shape[0] - 1, 0), dtype=np.int8)
    for idx in range(path.shape[0] - 1):
        out[idx] = -1
        for d in range(6):
            if _unsafe_step(path[idx], d, nt, ny, nx) == path[idx + 1]:
                ii = path[idx] % nx
                jj = (path[idx] // nx) % ny
                if (d == 0 and ii == nx - 1) or (d == 1 and ii == 0) or (d == 2 and jj == ny - 1) or (d == 3 and jj == 0):
                    continue
                out[idx] = d
                break
    return out


@njit(cache=True)
def edges_free(path, bits, nt, ny, nx):
    """True when every consecutive pair of ``path`` is joined by a free edge."""
    for idx in range(path.shape[0] - 1):
        ok = False
        for d in range(6):
            if step(path[idx], bits, d, nt, ny, nx) == path[idx + 1]:
                ok = True
                break
        if not ok:
            return False
    return True
