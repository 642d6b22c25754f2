"""Compiled (numba) kernels of the grid family.

The grid is :class:`planlab.core.occupancy.OccupancyGrid`'s ``moves`` flattened to
``j * nx + i``; ``offsets[d]`` is move d's flat step and ``costs[d]`` its cost
(:data:`~planlab.core.occupancy.MOVE_COSTS`).  A move whose bit is clear does not
exist (its cost is ∞).  The kernels trust what ``OccupancyGrid`` checks when it is
made: no move leaves the grid, and a move is free from both its ends.

Four queues, each where it is the fastest that is exact: Dijkstra's is a bucket
queue over ⌊g⌋ (moves cost at least 1); A*'s a radix heap over the bits of f when f
never falls (a consistent h, weight 1), else the shared lazy binary heap
(:mod:`planlab.core.search`); D* Lite's an indexed binary heap, which it needs for
Update and Remove.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.cpython.unsafe.numbers import leading_zeros  # LLVM's ctlz

# Everything this family takes from the shared kernels, in one place.
from planlab.core.lattice import enlarged
from planlab.core.search import heap_pop, heap_push

#: Heuristic codes the kernels take (see :data:`planlab.planners.grid.astar.HEURISTICS`).
ZERO, MANHATTAN, EUCLIDEAN, OCTILE = 0, 1, 2, 3
SQRT2 = math.sqrt(2.0)
#: First capacity of a queue's arrays (they double when full).
QUEUE_CAPACITY = 1024
#: Buckets of the radix heap: one per bit of a 64-bit key, and one for the key equal to the last popped.
RADIX_BUCKETS = 65
_NO_KEY = np.uint64(0xFFFFFFFFFFFFFFFF)


@njit(cache=True, inline="always")
def estimate(code, dj, di):
    """The distance estimate ``code`` across ``|Δj| = dj``, ``|Δi| = di`` cells."""
    if code == ZERO:
        return 0.0
    if code == MANHATTAN:
        return float(dj + di)
    if code == EUCLIDEAN:
        return math.sqrt(float(dj * dj + di * di))
    lo = min(dj, di)
    return float(max(dj, di) - lo) + SQRT2 * lo


@njit(cache=True, inline="always")
def heuristic(code, a, b, nx):
    """The distance estimate ``code`` between flat cells ``a`` and ``b``."""
    return estimate(code, abs(a // nx - b // nx), abs(a % nx - b % nx))


@njit(cache=True, inline="always")
def _estimate_after(code, uj, ui, d, steps, gj, gi):
    """The estimate from the cell one move ``d`` from ``(uj, ui)`` to ``(gj, gi)``."""
    return estimate(code, abs(uj + steps[d, 0] - gj), abs(ui + steps[d, 1] - gi))


@njit(cache=True, inline="always")
def _relax(u, moves, offsets, costs, g, parent, closed, cells, directions):
    """Relax the free moves out of ``u`` in move order; the cells whose g dropped go to
    ``cells[:count]`` (with the move that reached them in ``directions``).  Strict: the
    first predecessor to reach a cost keeps it."""
    count = 0
    m = moves[u]
    gu = g[u]
    for d in range(8):
        if m >> d & 1:
            v = u + offsets[d]
            cost = gu + costs[d]
            if cost < g[v] and not closed[v]:
                g[v] = cost
                parent[v] = u
                cells[count] = v
                directions[count] = d
                count += 1
    return count


# --------------------------------------------------------------------------- Dijkstra


@njit(cache=True)
def dijkstra_buckets(moves, offsets, costs, start, goal, g, parent):
    """Dijkstra with a bucket queue over ⌊g⌋ (Dial 1969), buckets as wide as the cheapest move.

    Every cell in the lowest bucket already has its final g (Dinitz 1978): a cell
    still queued has g >= the bucket's floor, and a move adds at least 1, so nothing
    can lower a cell of the bucket.  So the bucket is scanned in any order (last in,
    first out) with no heap; only three buckets are ever live (a move adds at most √2).
    Fills ``g`` (∞ where not reached) and ``parent`` (-1 at the start); with ``goal``
    < 0 runs until every reachable cell is settled.  Returns ``(expanded, found)``.
    """
    n = moves.shape[0]
    g[:] = np.inf
    closed = np.zeros(n, dtype=np.bool_)
    cells = np.empty(8, dtype=np.int64)
    directions = np.empty(8, dtype=np.int64)
    current = np.empty(QUEUE_CAPACITY, dtype=np.int64)
    following = np.empty(QUEUE_CAPACITY, dtype=np.int64)
    after = np.empty(QUEUE_CAPACITY, dtype=np.int64)
    g[start] = 0.0
    parent[start] = -1
    current[0] = start
    n_current = 1
    n_following = 0
    n_after = 0
    level = 0  # the floor of every g in ``current``
    expanded = 0
    while n_current + n_following + n_after > 0:
        while n_current > 0:
            n_current -= 1
            u = current[n_current]
            if closed[u]:
                continue
            closed[u] = True
            expanded += 1
            if u == goal:
                return expanded, True
            for q in range(_relax(u, moves, offsets, costs, g, parent, closed, cells, directions)):
                v = cells[q]
                if int(g[v]) == level + 1:
                    if n_following == following.shape[0]:
                        following = enlarged(following, n_following, 2 * n_following)
                    following[n_following] = v
                    n_following += 1
                else:
                    if n_after == after.shape[0]:
                        after = enlarged(after, n_after, 2 * n_after)
                    after[n_after] = v
                    n_after += 1
        current, following, after = following, after, current
        n_current, n_following, n_after = n_following, n_after, 0
        level += 1
    return expanded, False


# --------------------------------------------------------------------------- A*


@njit(cache=True)
def astar_radix(moves, offsets, steps, costs, nx, start, goal, code, g, parent):
    """A* with a consistent heuristic and weight 1, queued in a radix heap.

    With a consistent h, the f of the cells popped never decreases, so the queue can be
    a monotone one: a radix heap over the bits of f (Ahuja, Mehlhorn, Orlin & Tarjan
    1990; a non-negative float64 orders as its bit pattern).  Bucket b > 0 holds the
    keys whose highest bit differing from the last popped key is bit b - 1, bucket 0
    the keys equal to it; when bucket 0 runs out, the lowest non-empty bucket is split
    about its least key, all of it landing in lower buckets.  Ties (bitwise equal f) go
    to the cell queued last.  A key that rounding puts below the last popped one (f
    cannot fall under a consistent h) is taken as equal to it.  ``steps[d]`` is move
    d's ``(dj, di)``.  Fills ``g`` and ``parent``; returns ``(expanded, found)``.
    """
    n = moves.shape[0]
    g[:] = np.inf
    closed = np.zeros(n, dtype=np.bool_)
    cells = np.empty(8, dtype=np.int64)
    directions = np.empty(8, dtype=np.int64)
    capacity = 64
    keys = np.empty((RADIX_BUCKETS, capacity), dtype=np.uint64)
    vals = np.empty((RADIX_BUCKETS, capacity), dtype=np.int64)
    counts = np.zeros(RADIX_BUCKETS, dtype=np.int64)
    as_float = np.empty(1)
    as_bits = as_float.view(np.uint64)
    gj = goal // nx
    gi = goal - gj * nx
    g[start] = 0.0
    parent[start] = -1
    last = np.uint64(0)
    keys[0, 0] = last
    vals[0, 0] = start
    counts[0] = 1
    queued = 1
    expanded = 0
    while queued > 0:
        while counts[0] == 0 and queued > 0:
            b = 1
            while counts[b] == 0:
                b += 1
            least = _NO_KEY
            for p in range(counts[b]):
                if not closed[vals[b, p]]:
                    least = min(least, keys[b, p])
            if least != _NO_KEY:
                last = least
            for p in range(counts[b]):  # into empty lower buckets (no overflow); closed cells dropped
                v = vals[b, p]
                if closed[v]:
                    queued -= 1
                    continue
                key = keys[b, p]
                low = _radix_bucket(key, last)
                keys[low, counts[low]] = key
                vals[low, counts[low]] = v
                counts[low] += 1
            counts[b] = 0
        if queued == 0:
            break
        counts[0] -= 1
        queued -= 1
        u = vals[0, counts[0]]
        if closed[u]:
            continue
        closed[u] = True
        expanded += 1
        if u == goal:
            return expanded, True
        uj = u // nx
        ui = u - uj * nx
        for q in range(_relax(u, moves, offsets, costs, g, parent, closed, cells, directions)):
            v = cells[q]
            as_float[0] = g[v] + _estimate_after(code, uj, ui, directions[q], steps, gj, gi)
            key = max(as_bits[0], last)
            b = _radix_bucket(key, last)
            if counts[b] == capacity:
                keys = _grown_rows(keys, capacity)
                vals = _grown_rows(vals, capacity)
                capacity *= 2
            keys[b, counts[b]] = key
            vals[b, counts[b]] = v
            counts[b] += 1
            queued += 1
    return expanded, False


@njit(cache=True, inline="always")
def _radix_bucket(key, last):
    differ = key ^ last
    return 0 if differ == 0 else 64 - leading_zeros(differ)


@njit(cache=True)
def _grown_rows(values, count):
    """``values[:, :count]`` in a new array of twice the columns (the rest uninitialised)."""
    out = np.empty((values.shape[0], 2 * values.shape[1]), dtype=values.dtype)
    out[:, :count] = values[:, :count]
    return out


@njit(cache=True)
def astar_heap(moves, offsets, steps, costs, nx, start, goal, code, weight, g, parent):
    """Weighted A* (``f = g + weight * h``, any h) with the shared lazy binary heap.

    For keys that may fall (weight > 1, or an inconsistent h), where a monotone queue
    will not do.  A closed cell is never reopened; ties in f go to the larger g.
    Fills ``g`` and ``parent``; returns ``(expanded, found)``.
    """
    n = moves.shape[0]
    g[:] = np.inf
    closed = np.zeros(n, dtype=np.bool_)
    cells = np.empty(8, dtype=np.int64)
    directions = np.empty(8, dtype=np.int64)
    keys = np.empty(QUEUE_CAPACITY)
    ties = np.empty(QUEUE_CAPACITY)
    vals = np.empty(QUEUE_CAPACITY, dtype=np.int64)
    gj = goal // nx
    gi = goal - gj * nx
    g[start] = 0.0
    parent[start] = -1
    keys, ties, vals, size = heap_push(keys, ties, vals, 0, 0.0, 0.0, start)
    expanded = 0
    while size > 0:
        u, size = heap_pop(keys, ties, vals, size)
        if closed[u]:
            continue
        closed[u] = True
        expanded += 1
        if u == goal:
            return expanded, True
        uj = u // nx
        ui = u - uj * nx
        for q in range(_relax(u, moves, offsets, costs, g, parent, closed, cells, directions)):
            v = cells[q]
            f = g[v] + weight * _estimate_after(code, uj, ui, directions[q], steps, gj, gi)
            keys, ties, vals, size = heap_push(keys, ties, vals, size, f, -g[v], v)
    return expanded, False


@njit(cache=True)
def trace(parent, start, goal):
    """The flat cells from ``start`` to ``goal`` along ``parent`` (goal's chain must reach start)."""
    count = 1
    v = goal
    while v != start:
        v = parent[v]
        count += 1
    path = np.empty(count, dtype=np.int64)
    v = goal
    for idx in range(count - 1, -1, -1):
        path[idx] = v
        if idx > 0:
            v = parent[v]
    return path


# --------------------------------------------------------------------------- Bellman-Ford-Moore


@njit(cache=True)
def bellman_ford_moore(indptr, indices, weights, source, dist, parent):
    """Queue-based Bellman-Ford (Moore's FIFO rule) with negative-cycle detection.

    Fills ``dist`` and ``parent`` (-1: none).  A vertex is queued when its distance
    drops and it is not queued already.  Every ``n`` relaxations the parent graph is
    searched for a cycle (O(n), so O(1) per relaxation amortised): a cycle of the
    parent graph is always a negative cycle (each of its arcs was tight when set and
    distances only fall, so closing it needed a strict drop), and if a negative cycle
    is reachable one forms after finitely many relaxations (Cherkassky, Goldberg &
    Radzik 1999), so the search ends either way.
    Returns ``(scans, cycle_vertex)``: vertices taken from the queue, and a vertex on
    a negative cycle or -1.
    """
    n = indptr.shape[0] - 1
    for v in range(n):
        dist[v] = np.inf
        parent[v] = -1
    queue = np.empty(n, dtype=np.int64)
    queued = np.zeros(n, dtype=np.bool_)
    mark = np.zeros(n, dtype=np.int64)
    head = 0
    count = 1
    queue[0] = source
    queued[source] = True
    dist[source] = 0.0
    scans = 0
    relaxed = 0
    while count > 0:
        u = queue[head]
        head = head + 1 if head + 1 < n else 0
        count -= 1
        queued[u] = False
        scans += 1
        du = dist[u]
        for e in range(indptr[u], indptr[u + 1]):
            v = indices[e]
            candidate = du + weights[e]
            if candidate < dist[v]:
                dist[v] = candidate
                parent[v] = u
                relaxed += 1
                if not queued[v]:
                    tail = head + count
                    queue[tail - n if tail >= n else tail] = v
                    queued[v] = True
                    count += 1
        if relaxed >= n:
            relaxed = 0
            on_cycle = parent_cycle(parent, mark)
            if on_cycle >= 0:
                return scans, on_cycle
    return scans, -1


@njit(cache=True)
def parent_cycle(parent, mark):
    """A vertex on a cycle of the parent graph (each vertex points at its parent), or -1."""
    n = parent.shape[0]
    mark[:] = 0
    for s in range(n):
        v = s
        while v >= 0 and mark[v] == 0:
            mark[v] = s + 1
            v = parent[v]
        if v >= 0 and mark[v] == s + 1:
            return v
    return -1


@njit(cache=True)
def cycle_from(parent, vertex):
    """The cycle of the parent graph through ``vertex``, in arc order (``v[k] -> v[k + 1]``)."""
    count = 1
    v = parent[vertex]
    while v != vertex:
        v = parent[v]
        count += 1
    cycle = np.empty(count, dtype=np.int64)
    v = vertex
    for idx in range(count - 1, -1, -1):
        cycle[idx] = v
        v = parent[v]
    return cycle


# --------------------------------------------------------------------------- D* Lite's queue U
#
# An indexed binary heap over the cells: ``heap[:size]`` holds cells, ``pos[v]`` is v's
# place in it (-1: not in U) and ``k1[v], k2[v]`` its key, compared lexicographically.
# Unlike the lazy heap it supports Update and Remove, as D* Lite needs.


#: Relative difference under which two first key components count as equal (see :func:`key_less`).
KEY_TOLERANCE = 1e-10


@njit(cache=True, inline="always")
def key_less(a1, a2, b1, b2):
    """``[a1; a2] < [b1; b2]``, with first components equal when they differ by rounding only.

    A key's first component is a sum of move costs and heuristic values, 1 and √2 in
    cells: values equal in exact arithmetic may differ in their last bits, and D* Lite
    must then decide by the second component (a vertex behind the start, on a
    straight octile line, has the start's first component and a smaller second).
    Distinct exact values of ``p + q√2`` on a grid differ by far more than
    ``KEY_TOLERANCE``, relative, and rounding by far less.
    """
    if a1 == np.inf or b1 == np.inf:
        return a1 < b1 or (a1 == b1 and a2 < b2)
    if abs(a1 - b1) > KEY_TOLERANCE * max(1.0, abs(a1), abs(b1)):
        return a1 < b1
    return a2 < b2


@njit(cache=True, inline="always")
def _before(a, b, k1, k2):
    return key_less(k1[a], k2[a], k1[b], k2[b])


@njit(cache=True)
def _sift_up(heap, pos, k1, k2, p):
    v = heap[p]
    while p > 0:
        q = (p - 1) >> 1
        u = heap[q]
        if not _before(v, u, k1, k2):
            break
        heap[p] = u
        pos[u] = p
        p = q
    heap[p] = v
    pos[v] = p


@njit(cache=True)
def _sift_down(heap, pos, k1, k2, size, p):
    v = heap[p]
    while True:
        c = 2 * p + 1
        if c >= size:
            break
        if c + 1 < size and _before(heap[c + 1], heap[c], k1, k2):
            c += 1
        if not _before(heap[c], v, k1, k2):
            break
        heap[p] = heap[c]
        pos[heap[p]] = p
        p = c
    heap[p] = v
    pos[v] = p


@njit(cache=True)
def _queue_insert(heap, pos, k1, k2, size, v, a, b):
    k1[v] = a
    k2[v] = b
    heap[size] = v
    pos[v] = size
    _sift_up(heap, pos, k1, k2, size)
    return size + 1


@njit(cache=True)
def _queue_update(heap, pos, k1, k2, size, v, a, b):
    lower = key_less(a, b, k1[v], k2[v])
    k1[v] = a
    k2[v] = b
    if lower:
        _sift_up(heap, pos, k1, k2, pos[v])
    else:
        _sift_down(heap, pos, k1, k2, size, pos[v])


@njit(cache=True)
def _queue_remove(heap, pos, k1, k2, size, v):
    p = pos[v]
    pos[v] = -1
    size -= 1
    if p < size:
        last = heap[size]
        heap[p] = last
        pos[last] = p
        _sift_up(heap, pos, k1, k2, p)
        _sift_down(heap, pos, k1, k2, size, pos[last])
    return size


# --------------------------------------------------------------------------- D* Lite
#
# ``state`` (int64): [queue size, start, goal]; ``km`` is passed in.  Search runs from the
# goal: g(s) and rhs(s) estimate the cost from s to the goal; h(start, s) guides it.


@njit(cache=True, inline="always")
def _key1(s, g, rhs, start, km, code, nx):
    return min(g[s], rhs[s]) + heuristic(code, start, s, nx) + km


@njit(cache=True)
def _best_successor(s, moves, offsets, costs, g):
    """``min over s' in Succ(s) of c(s, s') + g(s')`` (∞ without successors)."""
    best = np.inf
    m = moves[s]
    for d in range(8):
        if m >> d & 1:
            value = costs[d] + g[s + offsets[d]]
            if value < best:
                best = value
    return best


@njit(cache=True)
def _update_vertex(u, g, rhs, heap, pos, k1, k2, size, start, km, code, nx):
    """UpdateVertex of the optimised D* Lite: queue u iff it is inconsistent, with its key."""
    if g[u] != rhs[u]:
        a = _key1(u, g, rhs, start, km, code, nx)
        b = min(g[u], rhs[u])
        if pos[u] >= 0:
            _queue_update(heap, pos, k1, k2, size, u, a, b)
        else:
            size = _queue_insert(heap, pos, k1, k2, size, u, a, b)
    elif pos[u] >= 0:
        size = _queue_remove(heap, pos, k1, k2, size, u)
    return size


@njit(cache=True)
def dstar_initialize(g, rhs, heap, pos, k1, k2, state, km, code, nx):
    """Initialize(): every g and rhs ∞, rhs(goal) = 0 and U = {goal}."""
    g[:] = np.inf
    rhs[:] = np.inf
    pos[:] = -1
    start = state[1]
    goal = state[2]
    rhs[goal] = 0.0
    state[0] = _queue_insert(heap, pos, k1, k2, 0, goal, heuristic(code, start, goal, nx) + km, 0.0)


@njit(cache=True)
def dstar_compute(moves, offsets, costs, g, rhs, heap, pos, k1, k2, state, km, code, nx):
    """ComputeShortestPath() of the optimised D* Lite (Koenig & Likhachev 2002, figure 4).

    Pred(u) = Succ(u) (the move graph is symmetric, with symmetric costs).
    Returns ``(expanded, rekeyed)``: vertices whose g was set (made consistent, or
    raised to ∞ to be repaired), and stale keys refreshed without an expansion.
    """
    size = state[0]
    start = state[1]
    goal = state[2]
    expanded = 0
    rekeyed = 0
    while size > 0:
        u = heap[0]
        s1 = _key1(start, g, rhs, start, km, code, nx)
        s2 = min(g[start], rhs[start])
        if not (key_less(k1[u], k2[u], s1, s2) or rhs[start] > g[start]):
            break
        new1 = _key1(u, g, rhs, start, km, code, nx)
        new2 = min(g[u], rhs[u])
        if key_less(k1[u], k2[u], new1, new2):
            _queue_update(heap, pos, k1, k2, size, u, new1, new2)
            rekeyed += 1
        elif g[u] > rhs[u]:
            g[u] = rhs[u]
            size = _queue_remove(heap, pos, k1, k2, size, u)
            expanded += 1
            m = moves[u]
            gu = g[u]
            for d in range(8):
                if m >> d & 1:
                    s = u + offsets[d]
                    if s != goal:
                        value = costs[d] + gu
                        if value < rhs[s]:
                            rhs[s] = value
                    size = _update_vertex(s, g, rhs, heap, pos, k1, k2, size, start, km, code, nx)
        else:
            g_old = g[u]
            g[u] = np.inf
            expanded += 1
            m = moves[u]
            for d in range(8):
                if m >> d & 1:
                    s = u + offsets[d]
                    if s != goal and rhs[s] == costs[d] + g_old:
                        rhs[s] = _best_successor(s, moves, offsets, costs, g)
                    size = _update_vertex(s, g, rhs, heap, pos, k1, k2, size, start, km, code, nx)
            size = _update_vertex(u, g, rhs, heap, pos, k1, k2, size, start, km, code, nx)
    state[0] = size
    return expanded, rekeyed


@njit(cache=True)
def dstar_update_edges(moves, new_moves, cells, offsets, costs, g, rhs, heap, pos, k1, k2, state, km, code, nx):
    """The edge-cost loop of D* Lite's main(): each directed move that changed, one at a time.

    ``moves`` (the search's own copy) is brought to ``new_moves`` on ``cells``, one
    directed edge (u, v) at a time as in the paper: a cheaper edge may lower rhs(u);
    a dearer one that rhs(u) was made of recomputes rhs(u) from u's successors; then
    UpdateVertex(u).  Returns the number of directed edges changed.
    """
    size = state[0]
    start = state[1]
    goal = state[2]
    changed = 0
    for idx in range(cells.shape[0]):
        u = cells[idx]
        diff = moves[u] ^ new_moves[u]
        if diff == 0:
            continue
        for d in range(8):
            if not (diff >> d & 1):
                continue
            v = u + offsets[d]
            c_old = costs[d] if moves[u] >> d & 1 else np.inf
            moves[u] ^= np.uint8(1 << d)
            c_new = costs[d] if moves[u] >> d & 1 else np.inf
            changed += 1
            if u != goal:
                if c_old > c_new:
                    rhs[u] = min(rhs[u], c_new + g[v])
                elif rhs[u] == c_old + g[v]:
                    rhs[u] = _best_successor(u, moves, offsets, costs, g)
            size = _update_vertex(u, g, rhs, heap, pos, k1, k2, size, start, km, code, nx)
    state[0] = size
    return changed


@njit(cache=True)
def greedy_path(moves, offsets, costs, g, start, goal):
    """From ``start``, step to the successor minimising c + g until the goal (ties: move order).

    Returns the flat cells, or an empty array if a step finds no finite successor or
    the walk exceeds the number of cells (neither happens after ComputeShortestPath
    with g(start) finite).
    """
    n = moves.shape[0]
    path = np.empty(16, dtype=np.int64)
    path[0] = start
    count = 1
    s = start
    while s != goal:
        best = np.inf
        nxt = -1
        m = moves[s]
        for d in range(8):
            if m >> d & 1:
                v = s + offsets[d]
                value = costs[d] + g[v]
                if value < best:
                    best = value
                    nxt = v
        if nxt < 0 or count > n:
            return np.empty(0, dtype=np.int64)
        if count == path.shape[0]:
            path = enlarged(path, count, 2 * count)
        path[count] = nxt
        count += 1
        s = nxt
    return path[:count].copy()
