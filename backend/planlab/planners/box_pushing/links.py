"""The box family's second goal field: the fewest straight segments from each voxel to the goal.

A*RR's exact turn bound (``links - 1`` turns from the start, its optimum) and its
pruning bound; :mod:`._query` computes it once per goal for the planners that need it.
``link_distance`` searches runs (each voxel's maximal chain of free edges on an axis);
``link_distance_rays``, the ray search it replaced, stays as the reference the tests and
``benchmarks/goal_fields_speed.py`` hold it against.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ...core.lattice import EDGE_T, EDGE_X, EDGE_Y, UNREACHED, VOXEL, ray_next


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
                w = ray_next(u, d, c, bits, nt, nx, plane)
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
                    w = ray_next(w, d, c, bits, nt, nx, plane)
        frontier, nxt = nxt, frontier
        size = count
        level += 1
    return links
