"""The planning core: geometry, environment model, C-space grid, kernels, verification.

No web, no database, no I/O beyond reading an environment file on request.
"""

from .cspace import CSpace, build, build_reference, content_key
from .environment import Environment, load_environment, parse_environment
from .errors import InvalidInput, PlanlabError
from .grid import DIRECTIONS, Grid, make_grid
from .problem import Problem, make_problem
from .result import Metrics, PlanResult, Segment
from .verify import PathVerifier, verify

__all__ = [
    "CSpace", "build", "build_reference", "content_key", "Environment", "load_environment", "parse_environment",
    "InvalidInput", "PlanlabError", "DIRECTIONS", "Grid", "make_grid", "Problem", "make_problem",
    "Metrics", "PlanResult", "Segment", "PathVerifier", "verify",
]
