"""Route graph (RG): the box-pushing paper's Algorithm 1.

Paper: *Object Path Planner for the Box Pushing Problem*, section 4.4.3.  Nodes are
the configurations where the box changes direction; from the start, every direction
whose neighbour decreases the wavefront is followed to the end of its strictly
decreasing straight run ("while Neighbor of NeighborPos on direction dir is valid"),
and that end becomes a child node; the graph grows breadth first until the goal is
reached, and the path to the goal node of smallest depth is returned.

Readings chosen: a node already in the graph is not added again (breadth-first
order makes its first depth the smallest); children are generated in ``order``
(default the paper's north, south, east, west, up, down).  Because each run is
maximal, consecutive runs differ in direction, so reconfigurations = depth - 1.
Like the greedy heuristics, RG only moves downhill in the wavefront, so its paths
also have the shortest number of moves.
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from ...core.result import PlanResult, not_found
from ._common import OrderedParams, from_voxels, grid_args, register_box_planner
from ._query import LatticeQuery
from ...core.lattice import sparse_index, sparse_member, step, unsafe_step


# --------------------------------------------------------------------------- kernels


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
            if cur != node and sparse_member(slot, queue, tail, cur) < 0:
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
            cur = unsafe_step(cur, dirs[idx], nt, ny, nx)
            total += 1
    out = np.empty(total, dtype=np.int64)
    out[0] = turns[0]
    n = 1
    for idx in range(1, turns.shape[0]):
        cur = turns[idx - 1]
        while cur != turns[idx]:
            cur = unsafe_step(cur, dirs[idx], nt, ny, nx)
            out[n] = cur
            n += 1
    return out


# --------------------------------------------------------------------------- planners


class RgParams(OrderedParams):
    pass


def plan_rg(problem, space, params: RgParams, query: LatticeQuery) -> PlanResult:
    started = time.perf_counter()
    if reason := query.unreachable_reason:
        return not_found("rg", reason)
    bits, nt, ny, nx = grid_args(space)
    turns, dirs, expanded = route_graph(bits, query.wavefront, query.start_flat, nt, ny, nx,
                                                params.order_array(), sparse_index("rg", nt * ny * nx))
    voxels = expand_runs(turns, dirs, nt, ny, nx)
    result = from_voxels("rg", space, voxels, time_ms=(time.perf_counter() - started) * 1000.0, expanded=int(expanded))
    result.extra["route_graph_depth"] = int(len(turns) - 1)
    return result


register_box_planner(id="rg", title="Route graph (RG)", section="4.4.3 (Algorithm 1)",
                     optimises="reconfigurations over paths of maximal downhill runs",
                     params_model=RgParams, plan=plan_rg, group="route_graph", needs=("wavefront",))
