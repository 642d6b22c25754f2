"""planlab: a planning workbench for robot path planning.

The few names a notebook needs::

    import planlab
    env = planlab.load_environment("environments/a-away-from-goal.json")
    space = planlab.build_cspace(env, resolution=0.5)
    result = planlab.plan(env, "rg", space=space)
    assert planlab.verify(env, result.path).ok
"""

from __future__ import annotations

from .core.cspace import CSpace
from .core.cspace import build as _build
from .core.environment import Environment, load_environment, parse_environment
from .core.errors import InvalidInput
from .core.grid import make_grid
from .core.problem import make_problem
from .core.result import PlanResult
from .core.verify import verify
from .planners import PLANNERS

__version__ = "0.1.0"


def build_cspace(env: Environment, resolution: float | None = None, theta_steps: int | None = None, mode: str = "exact") -> CSpace:
    """Build the C-space of ``env`` (resolution and θ-steps default to the file's or 200 cells / 72 layers)."""
    return _build(env, make_grid(env, resolution, theta_steps), mode)


def plan(env: Environment, planner: str = "rg", *, space: CSpace | None = None, start=None, goal=None, **params) -> PlanResult:
    """Plan one query with one planner; the result is verified (``result.verified``)."""
    from .core.verify import PathVerifier
    from .pipeline import plan_and_verify

    space = space or build_cspace(env)
    problem = make_problem(env, space, start, goal)
    spec = PLANNERS[planner] if planner in PLANNERS else None
    if spec is None:
        raise InvalidInput("planner", f"unknown planner {planner!r}; known: {', '.join(PLANNERS)}")
    return plan_and_verify(planner, problem, space, spec.parse_params(params), PathVerifier(env))


__all__ = ["load_environment", "parse_environment", "build_cspace", "plan", "verify", "PLANNERS", "Environment",
           "CSpace", "PlanResult", "InvalidInput", "__version__"]
