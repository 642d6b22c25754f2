"""A* on the C-space grid: classical (A*C) and reconfiguration-minimising (A*RR).

Paper: *Object Path Planner for the Box Pushing Problem*, section 4.4.4 and 5.1;
A* after Hart, Nilsson and Raphael (1968).

**A*C** minimises the cost of the moves: ``translation_cost`` per cell in x or y and
``rotation_cost`` per θ-layer step (both 1 by default, so the cost is the number of
moves and equals the wavefront distance).  Heuristic (``heuristic``):

* ``"wavefront"`` (default): ``max(manhattan, min(costs)·wavefront)``, where
  ``manhattan = translation_cost·(|Δi|+|Δj|) + rotation_cost·|Δk|`` (θ wrapped) and
  the goal's wavefront counts the fewest moves on the same graph.  Every move costs at
  least ``min(costs)`` and changes the wavefront by at most one, so both terms are
  consistent and so is their maximum; with unit costs the wavefront *is* the exact
  cost-to-go and A* expands only voxels of optimal paths.  The wavefront is shared
  with the other planners of the query (cached per goal by the pipeline).
* ``"manhattan"``: the first term alone, the paper's distance heuristic, for
  comparing expansions with its Table 2.

Either way the cost found is optimal; ties in f go to the larger g.

**A*RR**: the paper replaces g by "an additional cost associated to the amount of
changes of direction".  Reading chosen: the cost is lexicographic — first the number
of reconfigurations, then the number of moves as a tie-break — over states
(voxel, direction of the incoming move), so the search may move the box away from
the goal when that saves turns.  The first move is free.  It runs in two phases:

1. ``link_distance`` from the goal: the fewest straight segments from each voxel to
   the goal (a breadth-first search over straight rays).  The optimum is exactly
   ``links[start] - 1`` turns.
2. ``astar_turns``: Dijkstra's order on (turns, moves) over (voxel, direction) states,
   with A*'s pruning by the admissible bound ``max(links - 1, axes still to correct)``
   against that optimum and dominance between a voxel's states; only the states
   touched are stored.

So A*RR returns the fewest reconfigurations of any path on the grid — never more
than any of the other six heuristics — and, among those, the fewest moves.
"""

from __future__ import annotations

import time
from typing import Literal

import numpy as np
from numba import njit
from pydantic import Field

from ...core.result import PlanResult, not_found
from ._common import from_voxels, grid_args, register_box_planner
from ._query import LatticeQuery
from ..registry import PlannerParams
from ...core.lattice import enlarged, neighbours, sparse_index, sparse_member, sparse_value, unsafe_step
from ...core.search import astar_distance


# --------------------------------------------------------------------------- kernels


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
            vk = sparse_value(vslot, vmembers, vkeys, vcount, v, unseen)
            if (vk >> 32) < level and (vk & low) <= m0:
                continue  # dominated by the voxel's earlier state
            if vk == unseen:
                if vcount == vmembers.shape[0]:
                    vmembers = enlarged(vmembers, vcount, 2 * vcount)
                    vkeys = enlarged(vkeys, vcount, 2 * vcount)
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
                vk = sparse_value(vslot, vmembers, vkeys, vcount, nb, unseen)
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
                pt = sparse_member(slot, members, count, t)
                if pt >= 0:
                    if key[pt] & settled_bit or candidate >= key[pt]:
                        continue
                else:
                    if count == capacity:
                        capacity *= 2
                        members = enlarged(members, count, capacity)
                        key = enlarged(key, count, capacity)
                        came = enlarged(came, count, capacity)
                    pt = count
                    slot[t] = pt
                    members[pt] = t
                    count += 1
                key[pt] = candidate
                came[pt] = din
                if d == din:
                    if tail == fifo.shape[0]:
                        fifo = enlarged(fifo, tail, 2 * tail)
                    fifo[tail] = pt
                    tail += 1
                else:
                    if n_next == next_seeds.shape[0]:
                        next_seeds = enlarged(next_seeds, n_next, 2 * n_next)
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
        prev = unsafe_step(v, d ^ 1, nt, ny, nx)  # the opposite direction: 0<->1, 2<->3, 4<->5
        if came[p] >= 0:
            p = sparse_member(slot, members, count, came[p] * n + prev)
    path[0] = start
    return path, turns, moves, settled, order[: min(settled, record)]


# --------------------------------------------------------------------------- planners


class AstarCParams(PlannerParams):
    translation_cost: float = Field(1.0, gt=0.0, le=1e6, description="Cost of one move of one cell in x or y.")
    rotation_cost: float = Field(1.0, gt=0.0, le=1e6, description="Cost of one θ-layer step.")
    heuristic: Literal["wavefront", "manhattan"] = Field(
        "wavefront", description="'wavefront': the goal's wavefront scaled by the cheaper move (exact with unit costs); "
                                 "'manhattan': the paper's distance heuristic.")
    record_expansion: int = Field(0, ge=0, le=5_000_000, description="Keep the first N expanded voxels, in order, for replay.")


class AstarRRParams(PlannerParams):
    record_expansion: int = Field(0, ge=0, le=5_000_000, description="Keep the first N expanded voxels, in order, for replay.")


NO_FIELD = np.empty(0, dtype=np.int32)


def plan_astar_c(problem, space, params: AstarCParams, query: LatticeQuery) -> PlanResult:
    started = time.perf_counter()
    if reason := query.unreachable_reason:  # shared with the other planners of the query
        return not_found("astar_c", reason)
    bits, nt, ny, nx = grid_args(space)
    hfield = query.wavefront if params.heuristic == "wavefront" else NO_FIELD
    voxels, cost, expanded, order = astar_distance(
        bits, query.start_flat, query.goal_flat, nt, ny, nx,
        params.translation_cost, params.rotation_cost, params.record_expansion,
        hfield, min(params.translation_cost, params.rotation_cost), sparse_index("astar_c", nt * ny * nx),
    )
    elapsed = (time.perf_counter() - started) * 1000.0
    if len(voxels) == 0:
        return not_found("astar_c", "no path on the grid", time_ms=elapsed, expanded=int(expanded))
    return from_voxels("astar_c", space, voxels, time_ms=elapsed, expanded=int(expanded), cost=float(cost),
                       expansion=order if params.record_expansion else None)


def plan_astar_rr(problem, space, params: AstarRRParams, query: LatticeQuery) -> PlanResult:
    started = time.perf_counter()
    if reason := query.unreachable_reason:  # shared with the other planners of the query
        return not_found("astar_rr", reason)
    bits, nt, ny, nx = grid_args(space)
    links = query.links  # fewest straight segments to the goal: the exact turn count, and the pruning bound
    voxels, turns, moves, expanded, order = astar_turns(
        bits, query.start_flat, query.goal_flat, nt, ny, nx, params.record_expansion, links,
        sparse_index("astar_rr_states", 6 * nt * ny * nx), sparse_index("astar_rr_voxels", nt * ny * nx),
    )
    elapsed = (time.perf_counter() - started) * 1000.0
    if len(voxels) == 0:
        return not_found("astar_rr", "no path on the grid", time_ms=elapsed, expanded=int(expanded))
    result = from_voxels("astar_rr", space, np.asarray(voxels), time_ms=elapsed, expanded=int(expanded),
                         cost=float(turns), expansion=order if params.record_expansion else None)
    return result


register_box_planner(id="astar_c", title="Classical A* (A*C)", section="4.4.4, 5.1",
                     optimises="cost of moves (translation and rotation weights)",
                     params_model=AstarCParams, plan=plan_astar_c, group="astar", needs=("wavefront",))
register_box_planner(id="astar_rr", title="A* reducing reconfigurations (A*RR)", section="4.4.4",
                     optimises="reconfigurations (optimal), then moves",
                     params_model=AstarRRParams, plan=plan_astar_rr, group="astar", needs=("links",))
