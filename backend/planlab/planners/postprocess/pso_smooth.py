"""PSO path smoothing: particles move a path's via points to shorten it and cut its corners.

Paper: *Path Planning in Static and Dynamic Environments* (``../shared/papers/
path-planning-static-dynamic-environments.txt``), section 12.7 (PSO, eqs. 12.3-12.4)
and its use after D* in 12.10.1 and 12.11.2: "a path improvement stage requires
applying the PSO optimization method for further path enhancement by eliminating the
sharp edges and shortening the path", the cost being the trajectory length (eq. 12.5).

Readings chosen where the chapter is vague:

* **Particles.** "Each particle (the point that is chosen from D* path)": a particle is
  the vector of the ``m`` intermediate via points of a polyline start → via → goal
  (start and goal fixed).  The via points are chosen from the input path by a greedy
  shortcut (from each kept vertex, the farthest later vertex it sees), so the seed
  polyline is already collision-free and has few corners.  Particle 0 is that seed; the
  others are the seed moved by Gaussian noise of ``spread`` × its mean segment length.
* **Update** eqs. (12.3)-(12.4) (:func:`~.swarm.particle_swarm`) with inertia ``w`` and
  coefficients ``c1 + c2 ≤ 4``; velocities start uniform in ``±spread · vel_max`` and
  are clamped to ``±vel_max`` with ``vel_max = k · pos_max`` (``k`` =
  ``velocity_fraction``, the chapter's ``0.1 ≤ k ≤ 1``; ``pos_max`` the bounds' extent
  per axis); positions are clipped to the bounds less the radius.
* **Cost** = length (12.5) + ``turn_weight`` × the sum of the turning angles (0 by
  default: shortening alone removes zig-zags and stairs) + a penalty, larger than any
  feasible length, for each segment in collision.  With ``clearance`` > 0 a segment
  closer than ``clearance`` to an obstacle or a wall (beyond the radius) also costs
  ``clearance_weight`` × the shortfall: the via points move away from the corners they
  would touch, which leaves room for a later :func:`~.spline.spline`.
* **Result.** The best polyline is verified with shapely at the robot's radius; it is
  returned only when collision-free and shorter than the input; otherwise the input is
  returned, unchanged, and the message says why.  So this never returns a colliding
  path, and the input must itself be collision-free (a ``ValueError`` otherwise).
* Seeded (``seed``): the same inputs give the same path.

>>> from shapely.geometry import box
>>> stairs = [[1, 1], [1, 3], [3, 3], [3, 5], [5, 5], [5, 9], [9, 9]]
>>> result = pso_smooth(stairs, [box(6, 2, 8, 7)], (0, 0, 10, 10), radius=0.2)
>>> result.collision_free, result.length_after < result.length_before
(True, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ...core.swarm import DEFAULT_C1, DEFAULT_C2, DEFAULT_INERTIA, particle_swarm
from ...core.workspace import CLEARANCE_TOLERANCE, Workspace, as_path, path_length, segment_clearance

DEFAULT_PARTICLES = 30
DEFAULT_ITERATIONS = 100
#: ``k`` of ``vel_max = k · pos_max``.
DEFAULT_VELOCITY_FRACTION = 0.1
#: Noise of the initial particles around the seed, in mean seed segment lengths.
DEFAULT_SPREAD = 0.25
#: Cost of a unit of clearance shortfall, in units of length.
DEFAULT_CLEARANCE_WEIGHT = 10.0


@dataclass(frozen=True)
class SmoothResult:
    """What :func:`pso_smooth` reports (``path`` is a copy of the input when nothing better was found)."""

    path: np.ndarray
    length_before: float
    length_after: float
    improved: bool
    collision_free: bool
    min_clearance: float
    #: Intermediate via points the particles moved.
    via_points: int
    #: Best cost after the initial swarm and after each iteration.
    cost_curve: np.ndarray
    message: str

    @property
    def shortening(self) -> float:
        return self.length_before - self.length_after


def check_input(ws: Workspace, path) -> np.ndarray:
    """The path as an array, refused (``ValueError``) when it collides: post-processing needs a free path."""
    path = as_path(path)
    check = ws.check(path)
    if not check.collision_free:
        raise ValueError(f"the input path collides (segment {check.first_collision}, clearance {check.min_clearance:.3g})")
    return path


def pso_smooth(path, obstacles, bounds, *, radius: float = 0.0, clearance: float = 0.0,
               particles: int = DEFAULT_PARTICLES, iterations: int = DEFAULT_ITERATIONS,
               inertia: float = DEFAULT_INERTIA, c1: float = DEFAULT_C1, c2: float = DEFAULT_C2,
               velocity_fraction: float = DEFAULT_VELOCITY_FRACTION, spread: float = DEFAULT_SPREAD,
               turn_weight: float = 0.0, clearance_weight: float = DEFAULT_CLEARANCE_WEIGHT,
               seed: int = 0) -> SmoothResult:
    """Shorten ``path`` (``[n, 2]``, collision-free) by PSO over its via points (see the module docstring)."""
    ws = Workspace(tuple(obstacles), tuple(bounds), radius)
    path = check_input(ws, path)
    if clearance < 0:
        raise ValueError(f"clearance must be >= 0, got {clearance}")
    before = path_length(path)
    seed_path = path[_shortcut(path, *ws.kernel_args)]
    m = len(seed_path) - 2
    weights = np.array([10.0 * ws.diagonal + before, clearance, clearance_weight, turn_weight])
    if m == 0:
        best, curve = seed_path, np.array([path_length(seed_path)])
    else:
        best, curve = _swarm(ws, seed_path, weights, particles, iterations, inertia, c1, c2, velocity_fraction, spread,
                             np.random.default_rng(seed))
    for candidate, source in ((best, "PSO" if m else "the straight line"), (seed_path, "the shortcut seed")):
        check = ws.check(candidate)
        after = path_length(candidate)
        if check.collision_free and after < before - 1e-12 * max(1.0, before):
            message = f"{source}: {before:.4g} -> {after:.4g} ({m} via points)"
            return SmoothResult(candidate, before, after, True, True, check.min_clearance, m, curve, message)
    check = ws.check(path)
    return SmoothResult(path, before, before, False, True, check.min_clearance, m, curve,
                        "PSO found nothing shorter and collision-free: the input is returned")


def _swarm(ws, seed_path, weights, particles, iterations, inertia, c1, c2, velocity_fraction, spread, rng):
    """PSO over the seed's via points; the best polyline and the cost curve."""
    start, goal, via = seed_path[0], seed_path[-1], seed_path[1:-1]
    x0, y0, x1, y1 = ws.bounds
    vel_max = velocity_fraction * np.array([x1 - x0, y1 - y0])
    sigma = spread * path_length(seed_path) / (len(via) + 1)
    positions = via[None] + rng.normal(0.0, sigma, size=(particles, *via.shape))
    positions[0] = via
    velocities = rng.uniform(-1.0, 1.0, size=positions.shape) * vel_max * spread
    swarm = particle_swarm(lambda p: _costs(p, start, goal, *ws.kernel_args, weights), positions,
                           low=np.array([x0, y0]) + ws.radius, high=np.array([x1, y1]) - ws.radius, vel_max=vel_max,
                           iterations=iterations, rng=rng, velocities=velocities, inertia=inertia, c1=c1, c2=c2)
    return np.concatenate([start[None], swarm.best, goal[None]]), swarm.curve


@njit(cache=True)
def _shortcut(path, vertices, offsets, boxes, radius, bounds):
    """Indices kept by the greedy shortcut: from each kept vertex, the farthest later one it sees."""
    n = path.shape[0]
    keep = np.zeros(n, dtype=np.int64)
    kept = 1
    i = 0
    while i < n - 1:
        j = n - 1
        while j > i + 1:
            if segment_clearance(path[i, 0], path[i, 1], path[j, 0], path[j, 1], vertices, offsets, boxes, radius,
                                 bounds) >= -CLEARANCE_TOLERANCE:
                break
            j -= 1
        keep[kept] = j
        kept += 1
        i = j
    return keep[:kept]


@njit(cache=True)
def _costs(positions, start, goal, vertices, offsets, boxes, radius, bounds, weights):
    """Cost of each particle's polyline: length, collision penalty, clearance shortfall, turns."""
    penalty, clearance, clearance_weight, turn_weight = weights[0], weights[1], weights[2], weights[3]
    count, m = positions.shape[0], positions.shape[1]
    out = np.empty(count)
    for p in range(count):
        total = 0.0
        px, py = start[0], start[1]
        heading = np.nan
        for k in range(m + 1):
            qx = goal[0] if k == m else positions[p, k, 0]
            qy = goal[1] if k == m else positions[p, k, 1]
            total += math.hypot(qx - px, qy - py)
            c = segment_clearance(px, py, qx, qy, vertices, offsets, boxes, radius, bounds)
            if c < -CLEARANCE_TOLERANCE:
                total += penalty
            elif c < clearance:
                total += clearance_weight * (clearance - c)
            if turn_weight > 0.0 and (qx != px or qy != py):
                angle = math.atan2(qy - py, qx - px)
                if not np.isnan(heading):
                    turn = abs(angle - heading) % (2 * math.pi)
                    total += turn_weight * min(turn, 2 * math.pi - turn)
                heading = angle
            px, py = qx, qy
        out[p] = total
    return out
