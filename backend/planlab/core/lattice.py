"""The (x, y, θ) lattice every grid planner walks: its bits, moves and sparse sets (compiled).

The C-space is one ``uint8`` array ``bits[theta, y, x]`` flattened to ``(k*ny + j)*nx + i``:

* ``VOXEL`` (1): the configuration itself is in collision;
* ``EDGE_X`` (2), ``EDGE_Y`` (4), ``EDGE_T`` (8): the move to the +x, +y or +θ
  neighbour (θ wraps) is *not* collision-free.  An edge bit is also set when either
  end is blocked or the neighbour is off the grid, so a search only ever needs to
  test one edge bit per move.

Directions are numbered 0:+x 1:-x 2:+y 3:-y 4:+θ 5:-θ (see ``grid.DIRECTIONS``).

All kernels are compiled with ``cache=True`` so the first-call compile is paid once
per machine; benchmarks warm them up before timing.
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


@njit(cache=True, inline="always")
def ray_next(w, d, coordinate, bits, nt, nx, plane):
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
    return ray_next(flat, d, coordinate, bits, nt, nx, ny * nx)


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
def wrapped_distance(a, b, n):
    d = abs(a - b)
    return min(d, n - d)


@njit(cache=True)
def enlarged(values, count, capacity):
    """``values[:count]`` in a new array of ``capacity`` (the rest uninitialised)."""
    out = np.empty(capacity, dtype=values.dtype)
    out[:count] = values[:count]
    return out


@njit(cache=True, inline="always")
def sparse_member(slot, members, count, t):
    """Position of state ``t`` in the sparse set, or -1 (``slot`` may hold garbage)."""
    p = slot[t]
    if 0 <= p < count and members[p] == t:
        return p
    return -1


@njit(cache=True, inline="always")
def sparse_value(vslot, vmembers, vkeys, vcount, v, missing):
    """The value stored for ``v`` in a sparse map, or ``missing``."""
    p = vslot[v]
    if 0 <= p < vcount and vmembers[p] == v:
        return vkeys[p]
    return missing


@njit(cache=True)
def unsafe_step(flat, d, nt, ny, nx):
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
    out = np.empty(max(path.shape[0] - 1, 0), dtype=np.int8)
    for idx in range(path.shape[0] - 1):
        out[idx] = -1
        for d in range(6):
            if unsafe_step(path[idx], d, nt, ny, nx) == path[idx + 1]:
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
