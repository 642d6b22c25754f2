"""Greedy descents of the goal's wavefront: WRN, WPN, TCMR and TCLV.

Paper: *Object Path Planner for the Box Pushing Problem*, sections 4.3, 4.4.1,
4.4.2 and 5.1.  All four walk from the start voxel to the goal voxel, and every step
goes to a neighbour (over a free edge) with a strictly smaller wavefront value, so
each returns a path of exactly ``wavefront[start]`` moves: the shortest number of
moves under the 6-neighbourhood, whatever its turns.

Readings chosen where the paper is vague:

* **WRN** picks uniformly among the decreasing neighbours, with a seeded generator
  (``seed``), so a run can be repeated.
* **WPN** takes the first decreasing neighbour in a fixed ``order`` (default the
  paper's north, south, east, west, up, down: +y, -y, +x, -x, +θ, -θ).
* **TCMR** ("reaching measure", 4.4.1): at a turning point every decreasing
  direction is scored by the number of strictly decreasing free voxels that follow
  in a straight line; the best is followed *to the end of that run* (not one step),
  and the measure is taken again there.  Ties go to the earlier direction in
  ``order``.
* **TCLV** (4.4.2) is TCMR where a route that runs through a privileged layer
  (default the 0/90/180/270° layers) has its score multiplied by ``bonus`` (the
  paper's 11·2 = 22).  A translation in a privileged layer runs through it; a
  rotation counts when one of the layers it reaches is privileged, and then it stops
  at the first such layer, where "the reach measure is repeated".
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit
from pydantic import Field

from ...core.result import PlanResult, not_found
from ._common import OrderedParams, from_voxels, grid_args, register_box_planner
from ._query import LatticeQuery
from ...core.lattice import step


# --------------------------------------------------------------------------- kernels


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


# --------------------------------------------------------------------------- planners



class WrnParams(OrderedParams):
    seed: int = Field(0, ge=0, le=2**31 - 1, description="Seed of the random choice among decreasing neighbours.")


class WpnParams(OrderedParams):
    pass


class TcmrParams(OrderedParams):
    pass


class TclvParams(OrderedParams):
    privileged_deg: list[float] = Field(
        default_factory=lambda: [0.0, 90.0, 180.0, 270.0],
        max_length=3600,
        description="Orientations (degrees) whose θ-layers are privileged; each marks the layer nearest to it.",
    )
    bonus: float = Field(2.0, ge=1.0, le=1000.0, description="Factor applied to the reach of a route through a privileged layer.")


def _finish(planner_id, space, voxels, started, expanded) -> PlanResult:
    return from_voxels(planner_id, space, voxels, time_ms=(time.perf_counter() - started) * 1000.0, expanded=expanded)


def plan_wrn(problem, space, params: WrnParams, query: LatticeQuery) -> PlanResult:
    started = time.perf_counter()
    if reason := query.unreachable_reason:
        return not_found("wrn", reason)
    bits, nt, ny, nx = grid_args(space)
    voxels = descend(bits, query.wavefront, query.start_flat, nt, ny, nx, params.order_array(), True, params.seed)
    return _finish("wrn", space, voxels, started, len(voxels))


def plan_wpn(problem, space, params: WpnParams, query: LatticeQuery) -> PlanResult:
    started = time.perf_counter()
    if reason := query.unreachable_reason:
        return not_found("wpn", reason)
    bits, nt, ny, nx = grid_args(space)
    voxels = descend(bits, query.wavefront, query.start_flat, nt, ny, nx, params.order_array(), False, 0)
    return _finish("wpn", space, voxels, started, len(voxels))


def privileged_layers(theta_steps: int, degrees: list[float]) -> np.ndarray:
    """Boolean mask of the θ-layers nearest to each of ``degrees``."""
    mask = np.zeros(theta_steps, dtype=np.bool_)
    for angle in degrees:
        mask[int(round((angle % 360.0) / (360.0 / theta_steps))) % theta_steps] = True
    return mask


def _reach_plan(planner_id, query, space, params, privileged, bonus) -> PlanResult:
    started = time.perf_counter()
    if reason := query.unreachable_reason:
        return not_found(planner_id, reason)
    bits, nt, ny, nx = grid_args(space)
    voxels = reach_descent(bits, query.wavefront, query.start_flat, nt, ny, nx, params.order_array(), privileged, bonus)
    return _finish(planner_id, space, voxels, started, len(voxels))


def plan_tcmr(problem, space, params: TcmrParams, query: LatticeQuery) -> PlanResult:
    return _reach_plan("tcmr", query, space, params, np.zeros(space.grid.nt, dtype=np.bool_), 1.0)


def plan_tclv(problem, space, params: TclvParams, query: LatticeQuery) -> PlanResult:
    return _reach_plan("tclv", query, space, params, privileged_layers(space.grid.nt, params.privileged_deg), params.bonus)


for _id, _title, _section, _optimises, _model, _plan in (
    ("wrn", "Wavefront, random neighbour (WRN)", "4.3, 5.1", "moves (shortest in the 6-neighbourhood); turns not considered", WrnParams, plan_wrn),
    ("wpn", "Wavefront, predefined neighbour order (WPN)", "4.3, 5.1", "moves (shortest in the 6-neighbourhood); turns not considered", WpnParams, plan_wpn),
    ("tcmr", "Trajectory computation with reaching measure (TCMR)", "4.4.1", "reconfigurations, greedily, among shortest-move paths", TcmrParams, plan_tcmr),
    ("tclv", "Trajectory computation with layer validation (TCLV)", "4.4.2", "reconfigurations, greedily, preferring privileged orientations", TclvParams, plan_tclv),
):
    register_box_planner(id=_id, title=_title, section=_section, optimises=_optimises, params_model=_model, plan=_plan, group="wavefront_descent",
                         needs=("wavefront",))
