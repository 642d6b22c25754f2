"""Planners, one family per module, registered by id in :data:`PLANNERS`.

>>> sorted(PLANNERS)
['astar_c', 'astar_rr', 'rg', 'tclv', 'tcmr', 'wpn', 'wrn']
"""

from __future__ import annotations

from . import astar, route_graph, wavefront_descent  # noqa: F401  (registration)
from .registry import PLANNERS, PlannerParams, PlannerSpec, get_planner, register

#: The seven heuristics of the box-pushing paper, in the paper's order (Table 1).
BOX_PUSHING = ("wrn", "wpn", "astar_c", "astar_rr", "tcmr", "tclv", "rg")

__all__ = ["PLANNERS", "BOX_PUSHING", "PlannerParams", "PlannerSpec", "get_planner", "register"]
