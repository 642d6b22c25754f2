"""The planning core: geometry, environment model, C-space grid, kernels, verification.

No web, no database, no I/O beyond reading an environment file on request.  The
names below are loaded on first use (``planlab.core.build`` imports numba's kernels,
``planlab.core.InvalidInput`` does not), so that a command which needs only part of
the core starts fast.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "CSpace": "cspace", "build": "cspace", "build_reference": "cspace", "content_key": "cspace",
    "Environment": "environment", "load_environment": "environment", "parse_environment": "environment",
    "InvalidInput": "errors", "PlanlabError": "errors",
    "DIRECTIONS": "grid", "Grid": "grid", "make_grid": "grid",
    "Problem": "problem", "make_problem": "problem",
    "Metrics": "result", "PlanResult": "result", "Segment": "result",
    "PathVerifier": "verify", "verify": "verify",
}
__all__ = list(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
