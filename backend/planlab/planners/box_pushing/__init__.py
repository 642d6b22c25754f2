"""The box-pushing paper's seven heuristics over the (x, y, θ) lattice of a pushed box.

Paper: *Object Path Planner for the Box Pushing Problem* (``../shared/papers/box-pushing-object-path-planner.txt``).
Each module holds its planners and their compiled kernels: :mod:`.wavefront_descent`
(WRN, WPN, TCMR, TCLV), :mod:`.route_graph` (RG), :mod:`.astar` (A*C, A*RR).
"""

from __future__ import annotations

from ...core.cspace import build
from ..registry import arrange, register_space
from . import astar, route_graph, wavefront_descent  # noqa: F401  (registration)

#: The seven heuristics of the box-pushing paper, in the paper's order (Table 1): the order of ``all``.
BOX_PUSHING = ("wrn", "wpn", "astar_c", "astar_rr", "tcmr", "tclv", "rg")
arrange(BOX_PUSHING)
#: The box's C-space (the pipeline takes it from its provider, the service's cache, when it has one).
register_space("se2_lattice", build)

__all__ = ["BOX_PUSHING"]
