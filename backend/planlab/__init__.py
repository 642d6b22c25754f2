"""planlab: a planning workbench for robot path planning.

The few names a notebook needs::

    import planlab
    env = planlab.load_environment("environments/a-away-from-goal.json")
    space = planlab.build_cspace(env, resolution=0.5)
    result = planlab.plan(env, "rg", space=space)
    assert planlab.verify(env, result.path).ok
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

# Loaded on first use, so that `planlab --help` and the service's imports do not pay
# for numba's kernels and the planners until they need them.
_EXPORTS = {
    "CSpace": ".core.cspace", "Environment": ".core.environment", "load_environment": ".core.environment",
    "parse_environment": ".core.environment", "InvalidInput": ".core.errors", "PlanResult": ".core.result",
    "verify": ".core.verify", "PLANNERS": ".planners",
}


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value


def build_cspace(env, resolution: float | None = None, theta_steps: int | None = None, mode: str = "exact"):
    """Build the C-space of ``env`` (resolution and θ-steps default to the file's or 200 cells / 72 layers)."""
    from .core.cspace import build
    from .core.grid import make_grid

    return build(env, make_grid(env, resolution, theta_steps), mode)


def plan(env, planner: str = "rg", *, space=None, start=None, goal=None, **params):
    """Plan one query with one planner; the result is verified (``result.verified``).

    The goal's shared work (its wavefront, link distances) is cached per C-space and
    goal, so a second call for the same goal costs only the search and the check.
    """
    from .pipeline import plan_one

    return plan_one(env, planner, space=space or build_cspace(env), start=start, goal=goal, params=params)


__all__ = ["load_environment", "parse_environment", "build_cspace", "plan", "verify", "PLANNERS", "Environment",
           "CSpace", "PlanResult", "InvalidInput", "__version__"]
