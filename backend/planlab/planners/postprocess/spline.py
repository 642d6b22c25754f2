"""Cubic-spline smoothing of a path through via points chosen from it, re-checked.

Paper: *Path Planning in Static and Dynamic Environments* (``../shared/papers/
path-planning-static-dynamic-environments.txt``), section 12.9 and 12.9.2: after
APF-PSO "a spline equation was used for smoothing the path and producing a final
smoothed trajectory" (Figs. 12.10, 12.12).  The chapter names neither the spline nor
its via points.

Readings chosen:

* **Spline**: a natural cubic spline (``scipy.interpolate.CubicSpline``,
  ``bc_type="natural"``) of x and y against the chord length between via points,
  sampled every ``sample_spacing`` of parameter (default: 1/500 of the bounds'
  diagonal), so the curve passes through every via point.
* **Via points** are taken from the input, with points added every ``via_spacing / 8``
  along its segments: at first one per ``via_spacing`` of arc length (default: 1/20 of
  the diagonal); the two ends are always kept.
* **Re-check**: the sampled curve is verified with shapely.  When it collides, then in
  each stretch between two via points where it does, the input point of that stretch
  nearest its first colliding sample is added as a via point, and the spline is fitted
  again, for at most ``max_refinements`` rounds; if it still collides the input path is
  returned (``fell_back``) and the message says so.  A curve that must pass a corner
  where the input touches an obstacle (clearance 0) cannot be smooth and free at once:
  give such paths room first (``pso_smooth(..., clearance=...)``).
* The input must be collision-free (``ValueError`` otherwise).

>>> result = spline([[1, 1], [1, 5], [5, 5], [5, 9]], [], (0, 0, 10, 10), via_spacing=1.0)
>>> result.collision_free, result.fell_back, result.added_via_points
(True, False, 0)
>>> bool(np.all(np.abs(result.path - result.via_points[:, None]).sum(axis=2).min(axis=1) < 1e-9))  # through them
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .pso_smooth import check_input
from ...core.workspace import CLEARANCE_TOLERANCE, Workspace, path_length

#: Rounds of added via points before falling back to the input.
DEFAULT_MAX_REFINEMENTS = 12


@dataclass(frozen=True)
class SplineResult:
    """What :func:`spline` reports."""

    path: np.ndarray
    via_points: np.ndarray
    length_before: float
    length_after: float
    collision_free: bool
    min_clearance: float
    #: Via points added because the curve collided, and the rounds that added them.
    added_via_points: int
    refinements: int
    #: True when the curve still collided and the input path is returned.
    fell_back: bool
    message: str

    @property
    def shortening(self) -> float:
        return self.length_before - self.length_after


def spline(path, obstacles, bounds, *, radius: float = 0.0, via_spacing: float | None = None,
           sample_spacing: float | None = None, max_refinements: int = DEFAULT_MAX_REFINEMENTS) -> SplineResult:
    """Smooth ``path`` (``[n, 2]``, collision-free) with a cubic spline (see the module docstring)."""
    ws = Workspace(tuple(obstacles), tuple(bounds), radius)
    path = _without_repeats(check_input(ws, path))
    before = path_length(path)
    if len(path) < 3:
        check = ws.check(path)
        return SplineResult(path, path.copy(), before, before, True, check.min_clearance, 0, 0, False,
                            "fewer than three distinct points: the path is its own spline")
    via_spacing = ws.diagonal / 20 if via_spacing is None else float(via_spacing)
    sample_spacing = ws.diagonal / 500 if sample_spacing is None else float(sample_spacing)
    dense = densify(path, via_spacing / 8)
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(dense, axis=0).T))])
    chosen = _thin(arc, via_spacing)
    initial = len(chosen)
    added = rounds = 0
    while True:
        via = dense[chosen]
        smooth, stretch = _sample(via, sample_spacing)
        check = ws.check(smooth)
        if check.collision_free:
            return SplineResult(smooth, via, before, path_length(smooth), True, check.min_clearance, added, rounds, False,
                                f"cubic spline through {len(via)} via points ({added} added in {rounds} rounds)")
        if rounds == max_refinements:
            break
        bad = np.flatnonzero(check.clearances < -CLEARANCE_TOLERANCE)
        firsts = bad[np.unique(stretch[bad], return_index=True)[1]]  # first colliding sample of each stretch
        added_now = []
        for sample in firsts:
            k = stretch[sample]
            between = np.arange(chosen[k] + 1, chosen[k + 1])
            if len(between):
                added_now.append(between[np.argmin(np.hypot(*(dense[between] - smooth[sample]).T))])
        if not added_now:
            break
        chosen = np.union1d(chosen, added_now)
        added, rounds = len(chosen) - initial, rounds + 1
    check = ws.check(path)
    return SplineResult(path, dense[chosen], before, before, True, check.min_clearance, added, rounds, True,
                        f"the spline still collided after {rounds} rounds ({added} via points added): "
                        "the input path is returned")


def _sample(via: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """The natural cubic spline through ``via`` against chord length, sampled every ``spacing`` and at every via point.

    Also the stretch (index of the via interval) of each sample.
    """
    from scipy.interpolate import CubicSpline  # scipy is needed only here

    chord = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(via, axis=0).T))])
    curve = CubicSpline(chord, via, bc_type="natural")
    samples = max(2, math.ceil(chord[-1] / spacing) + 1)
    u = np.unique(np.concatenate([np.linspace(0.0, chord[-1], samples), chord]))
    stretch = np.clip(np.searchsorted(chord, u, side="right") - 1, 0, len(via) - 2)
    return curve(u), stretch


def densify(path: np.ndarray, spacing: float) -> np.ndarray:
    """``path`` with points added along each segment so that none is longer than ``spacing`` (vertices kept)."""
    pieces = np.maximum(1, np.ceil(np.hypot(*np.diff(path, axis=0).T) / spacing - 1e-9)).astype(int)
    parts = [path[i] + (path[i + 1] - path[i]) * (np.arange(k)[:, None] / k) for i, k in enumerate(pieces)]
    return np.concatenate(parts + [path[-1:]])


def _without_repeats(path: np.ndarray) -> np.ndarray:
    keep = np.concatenate([[True], np.hypot(*np.diff(path, axis=0).T) > 0])
    return path[keep]


def _thin(arc: np.ndarray, spacing: float) -> np.ndarray:
    """Indices of vertices at least ``spacing`` of arc apart, from the first; the last always kept."""
    chosen = [0]
    for index in range(1, len(arc) - 1):
        if arc[index] - arc[chosen[-1]] >= spacing and arc[-1] - arc[index] >= spacing / 2:
            chosen.append(index)
    chosen.append(len(arc) - 1)
    return np.array(chosen)
