"""Quintic (fifth-order polynomial) time parameterisation through via points.

Paper: *Path Planning in Static and Dynamic Environments* (``../shared/papers/
path-planning-static-dynamic-environments.txt``), sections 12.8.1-12.8.3: via points are
selected from the planned path and "quintic fifth-order polynomial equations are used
to add the required smoothness action and guarantee generating a smooth trajectory at a
specific time"; "a checking function is applied for checking and testing the generated
segments within the free Cartesian space".  The chapter cites the equations
(Sreenivasulu 2012) without printing them.

Each segment ``j`` between via points ``p_j`` and ``p_{j+1}`` is, per axis,
``q(t) = c0 + c1 t + ... + c5 t⁵`` on ``[0, T_j]`` with position, velocity and
acceleration given at both ends (six conditions, the classic quintic blend).

Readings chosen:

* **End conditions**: zero velocity and acceleration at the first and last via point.
* **Interior via points**: velocity by the usual heuristic, per axis the mean of the
  two adjacent segments' average velocities, or 0 where they differ in sign (the
  trajectory stops along that axis: a sharp corner is taken at rest); acceleration 0.
  Positions, velocities and accelerations are therefore continuous.
* **Durations from a speed limit**: ``T_j`` starts at ``length_j / max_speed`` and is
  stretched, segment by segment, while the segment's peak speed (sampled) exceeds
  ``max_speed``; a last uniform stretch makes every returned sample's speed at most
  ``max_speed``.
* **Check**: the trajectory is sampled every ``dt`` (default 0.01 s, the chapter's
  sample time ``T_s``; every via time is a sample) and verified with shapely.  A
  segment that collides gets zero velocity at both its via points, which makes it the
  straight rest-to-rest move between them (``10τ³ - 15τ⁴ + 6τ⁵`` along the chord), and
  the trajectory is computed again; since the input polyline is free, this ends with a
  free trajectory.  ``stops`` counts the via points stopped this way.
* The input must be collision-free (``ValueError`` otherwise); repeated points are dropped.

>>> result = quintic([[0, 0], [2, 0], [4, 1]], [], (-1, -1, 5, 5), max_speed=1.0)
>>> bool(np.allclose(result.velocities[[0, -1]], 0) and np.allclose(result.accelerations[[0, -1]], 0))
True
>>> bool(np.abs(np.hypot(*result.velocities.T)).max() <= 1.0 + 1e-9), result.collision_free
(True, True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .pso_smooth import check_input
from .spline import _without_repeats
from ...core.workspace import Workspace, path_length

DEFAULT_MAX_SPEED = 1.0
#: The chapter's sample time T_s (seconds).
DEFAULT_DT = 0.01
#: Samples per segment when its peak speed is estimated (odd: the middle, where a rest-to-rest move peaks, is one).
PEAK_SAMPLES = 65
#: Rounds of per-segment stretching before the last uniform stretch.
STRETCH_ROUNDS = 50


@dataclass(frozen=True)
class QuinticResult:
    """A timed trajectory: ``times[k]`` and the position, velocity, acceleration ``[k, 2]`` there."""

    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    via_points: np.ndarray
    via_times: np.ndarray
    length_before: float
    length_after: float
    collision_free: bool
    min_clearance: float
    #: Interior via points where the trajectory was made to stop to stay collision-free.
    stops: int
    message: str

    @property
    def path(self) -> np.ndarray:
        return self.positions

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    @property
    def shortening(self) -> float:
        return self.length_before - self.length_after


def quintic(path, obstacles, bounds, *, radius: float = 0.0, max_speed: float = DEFAULT_MAX_SPEED,
            dt: float = DEFAULT_DT) -> QuinticResult:
    """Time-parameterise the via points ``path`` (``[n, 2]``, collision-free) with quintic segments."""
    if not (max_speed > 0 and dt > 0):
        raise ValueError("need max_speed > 0 and dt > 0")
    ws = Workspace(tuple(obstacles), tuple(bounds), radius)
    via = _without_repeats(check_input(ws, path))
    before = path_length(via)
    if len(via) == 1:
        zero = np.zeros((1, 2))
        return QuinticResult(np.zeros(1), via.copy(), zero, zero, via.copy(), np.zeros(1), 0.0, 0.0, True,
                             ws.check(via).min_clearance, 0, "a single point: nothing to move")
    lengths = np.hypot(*np.diff(via, axis=0).T)
    rest = np.zeros(len(via), dtype=bool)
    rest[[0, -1]] = True
    while True:
        durations = _durations(via, lengths / max_speed, rest, max_speed)
        times, positions, velocities, accelerations, segment = _sample(via, durations, rest, dt)
        for _ in range(STRETCH_ROUNDS):  # the samples' own peak: a last, tiny stretch when it is over the limit
            ratio = np.hypot(*velocities.T).max() / max_speed
            if ratio <= 1.0:
                break
            durations = durations * ratio * (1 + 1e-12)
            times, positions, velocities, accelerations, segment = _sample(via, durations, rest, dt)
        check = ws.check(positions)
        if check.collision_free or rest.all():
            break
        bad = segment[check.first_collision]
        rest[[bad, bad + 1]] = True
    stops = int(rest[1:-1].sum())
    via_times = np.concatenate([[0.0], np.cumsum(durations)])
    message = (f"quintic through {len(via)} via points in {via_times[-1]:.4g} s"
               + (f"; stopped at {stops} via points to stay collision-free" if stops else ""))
    return QuinticResult(times, positions, velocities, accelerations, via, via_times, before, path_length(positions),
                         check.collision_free, check.min_clearance, stops, message)


def _via_states(via, durations, rest):
    """Velocity and acceleration at each via point (the heuristic, zero where ``rest``)."""
    average = np.diff(via, axis=0) / durations[:, None]
    before, after = average[:-1], average[1:]
    inner = np.where(np.sign(before) == np.sign(after), 0.5 * (before + after), 0.0)
    velocity = np.zeros_like(via)
    velocity[1:-1] = inner
    velocity[rest] = 0.0
    return velocity, np.zeros_like(via)


def _coefficients(via, durations, rest):
    """``c[k, j, axis]``: the six coefficients of each segment's quintic."""
    velocity, acceleration = _via_states(via, durations, rest)
    p0, p1 = via[:-1], via[1:]
    v0, v1 = velocity[:-1], velocity[1:]
    a0, a1 = acceleration[:-1], acceleration[1:]
    t = durations[:, None]
    c3 = (20 * (p1 - p0) - (8 * v1 + 12 * v0) * t - (3 * a0 - a1) * t**2) / (2 * t**3)
    c4 = (30 * (p0 - p1) + (14 * v1 + 16 * v0) * t + (3 * a0 - 2 * a1) * t**2) / (2 * t**4)
    c5 = (12 * (p1 - p0) - 6 * (v1 + v0) * t - (a0 - a1) * t**2) / (2 * t**5)
    return np.stack([p0, v0, a0 / 2, c3, c4, c5])


def _evaluate(c, t):
    """Position, velocity, acceleration of segments ``c[:, j]`` at local times ``t[j, s]``."""
    t = t[..., None]
    c = c[:, :, None, :]
    position = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))))
    velocity = c[1] + t * (2 * c[2] + t * (3 * c[3] + t * (4 * c[4] + t * 5 * c[5])))
    acceleration = 2 * c[2] + t * (6 * c[3] + t * (12 * c[4] + t * 20 * c[5]))
    return position, velocity, acceleration


def _peaks(via, durations, rest):
    c = _coefficients(via, durations, rest)
    t = durations[:, None] * np.linspace(0.0, 1.0, PEAK_SAMPLES)[None, :]
    _, velocity, _ = _evaluate(c, t)
    return np.hypot(velocity[..., 0], velocity[..., 1]).max(axis=1)


def _durations(via, durations, rest, max_speed):
    durations = durations.copy()
    for _ in range(STRETCH_ROUNDS):
        ratio = _peaks(via, durations, rest) / max_speed
        if ratio.max() <= 1.0:
            break
        durations *= np.maximum(ratio, 1.0)
    return durations * max(1.0, _peaks(via, durations, rest).max() / max_speed)


def _sample(via, durations, rest, dt):
    c = _coefficients(via, durations, rest)
    counts = np.maximum(1, np.ceil(durations / dt - 1e-9)).astype(int)
    starts = np.concatenate([[0.0], np.cumsum(durations)])
    times, positions, velocities, accelerations, segment = [], [], [], [], []
    for j, count in enumerate(counts):
        local = durations[j] * np.arange(count) / count
        p, v, a = _evaluate(c[:, j:j + 1], local[None, :])
        times.append(starts[j] + local)
        positions.append(p[0])
        velocities.append(v[0])
        accelerations.append(a[0])
        segment.append(np.full(count, j))
    times.append(starts[-1:])
    positions.append(via[-1:])
    velocities.append(np.zeros((1, 2)))
    accelerations.append(np.zeros((1, 2)))
    segment.append([len(counts) - 1])
    return (np.concatenate(times), np.concatenate(positions), np.concatenate(velocities),
            np.concatenate(accelerations), np.concatenate(segment).astype(int))
