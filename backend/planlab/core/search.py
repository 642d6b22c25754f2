"""Planner-agnostic compiled search over the lattice: the BFS distance field, one binary heap, one backtrack, weighted A*.

Every family's searches build on these (the box-pushing planners, later the grid
family): :func:`wavefront` is the breadth-first distance from a goal over free edges;
:func:`heap_push`/:func:`heap_pop` a binary min-heap on (key, tie) pairs that grows as
needed; :func:`backtrack` walks a predecessor map back from the goal;
:func:`astar_distance` weighted A* over the 6-neighbourhood.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .lattice import EDGE_T, EDGE_X, EDGE_Y, UNREACHED, VOXEL, enlarged, neighbours, sparse_member, wrapped_distance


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
def heap_push(keys, ties, vals, size, key, tie, val):
    if size == keys.shape[0]:
        grow = max(2 * size, 16)
        keys = enlarged(keys, size, grow)
        ties = enlarged(ties, size, grow)
        vals = enlarged(vals, size, grow)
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
def heap_pop(keys, ties, vals, size):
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


@njit(cache=True, inline="always")
def _astar_h(v, nx, ny, nt, plane, gi, gj, gk, w_move, w_turn, hfield, h_scale):
    h = w_move * (abs(v % nx - gi) + abs((v // nx) % ny - gj)) + w_turn * wrapped_distance(v // plane, gk, nt)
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
    keys, ties, vals, size = heap_push(keys, ties, vals, size, h0, 0.0, start)
    expanded = 0
    found = False
    nbs = np.empty(6, dtype=np.int64)
    while size > 0:
        cur, size = heap_pop(keys, ties, vals, size)
        pc = sparse_member(slot, members, count, cur)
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
            pn = sparse_member(slot, members, count, nb)
            if pn >= 0:
                if closed[pn] or cost >= g[pn]:
                    continue
            else:
                if count == capacity:
                    capacity *= 2
                    members = enlarged(members, count, capacity)
                    g = enlarged(g, count, capacity)
                    came = enlarged(came, count, capacity)
                    closed = enlarged(closed, count, capacity)
                pn = count
                slot[nb] = pn
                members[pn] = nb
                closed[pn] = False
                count += 1
            g[pn] = cost
            came[pn] = cur
            h = _astar_h(nb, nx, ny, nt, plane, gi, gj, gk, w_move, w_turn, hfield, h_scale)
            keys, ties, vals, size = heap_push(keys, ties, vals, size, cost + h, -cost, nb)
    if not found:
        return np.empty(0, dtype=np.int64), np.inf, expanded, order[: min(expanded, record)]
    path = backtrack(slot, members, count, came, start, goal)
    return path, g[sparse_member(slot, members, count, goal)], expanded, order[: min(expanded, record)]


@njit(cache=True)
def backtrack(slot, members, count, came, start, goal):
    """The path ``start .. goal`` from a predecessor map kept in a sparse set.

    ``came[p]`` is the predecessor of ``members[p]`` (the start is its own); the set's
    index is ``slot`` with ``count`` members (see :func:`planlab.core.lattice.sparse_index`).
    """
    length = 1
    v = goal
    while v != start:
        v = came[sparse_member(slot, members, count, v)]
        length += 1
    path = np.empty(length, dtype=np.int64)
    v = goal
    for idx in range(length - 1, -1, -1):
        path[idx] = v
        v = came[sparse_member(slot, members, count, v)]
    return path
