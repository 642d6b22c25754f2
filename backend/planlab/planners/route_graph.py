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

from ..core import kernels
from ..core.result import PlanResult, from_voxels, not_found
from ._common import PAPER, OrderedParams, grid_args
from .registry import PlannerSpec, register


class RgParams(OrderedParams):
    pass


def plan_rg(problem, space, params: RgParams) -> PlanResult:
    started = time.perf_counter()
    if reason := problem.unreachable_reason:
        return not_found("rg", reason)
    bits, nt, ny, nx = grid_args(space)
    turns, dirs, expanded = kernels.route_graph(bits, problem.wavefront, problem.start_flat, nt, ny, nx,
                                                params.order_array(), kernels.sparse_index("rg", nt * ny * nx))
    voxels = kernels.expand_runs(turns, dirs, nt, ny, nx)
    result = from_voxels("rg", space, voxels, time_ms=(time.perf_counter() - started) * 1000.0, expanded=int(expanded))
    result.extra["route_graph_depth"] = int(len(turns) - 1)
    return result


register(PlannerSpec(id="rg", title="Route graph (RG)", paper=PAPER, section="4.4.3 (Algorithm 1)",
                     robot_kinds=("point", "polygon"), optimises="reconfigurations over paths of maximal downhill runs",
                     params_model=RgParams, plan=plan_rg, family="route_graph", needs=("wavefront",)))
