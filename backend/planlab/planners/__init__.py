"""Planners, one package per family (each owning its kernels), registered by id in :data:`PLANNERS`.

>>> sorted({spec.family for spec in PLANNERS.values()})
['box_pushing', 'bug', 'fields', 'grid']
>>> [pid for pid, spec in PLANNERS.items() if spec.family == "box_pushing"]
['wrn', 'wpn', 'astar_c', 'astar_rr', 'tcmr', 'tclv', 'rg']
"""

from __future__ import annotations

from .box_pushing import BOX_PUSHING  # first: the paper's seven lead "all"
from . import bug, fields, grid  # noqa: F401,E402  (registration of the families' planners)
from .registry import PLANNERS, PlannerParams, PlannerSpec, get_planner, register

__all__ = ["PLANNERS", "BOX_PUSHING", "PlannerParams", "PlannerSpec", "get_planner", "register"]
