"""Planners, one package per family (each owning its kernels), registered by id in :data:`PLANNERS`.

>>> sorted(PLANNERS)
['astar_c', 'astar_rr', 'rg', 'tclv', 'tcmr', 'wpn', 'wrn']
"""

from __future__ import annotations

from .box_pushing import BOX_PUSHING  # registration of the family's planners
from .registry import PLANNERS, PlannerParams, PlannerSpec, get_planner, register

__all__ = ["PLANNERS", "BOX_PUSHING", "PlannerParams", "PlannerSpec", "get_planner", "register"]
