"""Particle swarm optimisation, as section 12.7 of the path-planning chapter writes it.

Paper: *Path Planning in Static and Dynamic Environments* (``../shared/papers/
path-planning-static-dynamic-environments.txt``), section 12.7, eqs. (12.3)-(12.4):

``vel ← w·vel + c1·r1·(pbest - pos) + c2·r2·(gbest - pos)``, ``pos ← pos + vel``, with
``r1, r2`` uniform in [0, 1] per coordinate, ``c1 + c2 ≤ 4``, velocities clamped to
``±vel_max`` (``vel_max = k · pos_max``, ``0.1 ≤ k ≤ 1``).  Positions are also clipped
to the search box (a reading: the chapter only says the clamp "decreases the chance" of
leaving it).  :func:`~planlab.planners.postprocess.pso_smooth.pso_smooth` moves via points with it and
:func:`~planlab.planners.fields.apf_pso.apf_pso` tunes the field's factors.

>>> result = particle_swarm(lambda p: ((p - 0.3) ** 2).sum(axis=1), np.random.default_rng(0).uniform(-1, 1, (8, 2)),
...                         low=-1, high=1, vel_max=0.5, iterations=40, rng=np.random.default_rng(1))
>>> bool(np.allclose(result.best, 0.3, atol=1e-3)), bool(np.all(np.diff(result.curve) <= 0))
(True, True)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

#: Inertia and the cognitive and social coefficients (Clerc's constriction values; c1 + c2 ≤ 4).
DEFAULT_INERTIA = 0.72
DEFAULT_C1 = 1.49
DEFAULT_C2 = 1.49


@dataclass(frozen=True)
class SwarmResult:
    #: The global best position (one particle's shape).
    best: np.ndarray
    best_cost: float
    #: The global best cost after the initial swarm and after each iteration (non-increasing).
    curve: np.ndarray


def particle_swarm(cost: Callable[[np.ndarray], np.ndarray], positions: np.ndarray, *, low, high, vel_max,
                   iterations: int, rng: np.random.Generator, velocities: np.ndarray | None = None,
                   inertia: float = DEFAULT_INERTIA, c1: float = DEFAULT_C1, c2: float = DEFAULT_C2) -> SwarmResult:
    """Minimise ``cost`` (all particles at once: ``[P, ...] -> [P]``) from the swarm ``positions``.

    ``low``, ``high`` and ``vel_max`` broadcast against one particle; ``velocities`` start at 0 unless given.
    """
    if c1 + c2 > 4 or iterations < 0 or len(positions) < 1:
        raise ValueError("need c1 + c2 <= 4, iterations >= 0 and at least one particle")
    positions = np.clip(np.array(positions, dtype=np.float64), low, high)
    velocities = np.zeros_like(positions) if velocities is None else np.array(velocities, dtype=np.float64)
    costs = np.asarray(cost(positions), dtype=np.float64)
    best_positions, best_costs = positions.copy(), costs.copy()
    leader = int(np.argmin(best_costs))
    curve = [best_costs[leader]]
    for _ in range(iterations):
        r1 = rng.random(positions.shape)
        r2 = rng.random(positions.shape)
        velocities = (inertia * velocities + c1 * r1 * (best_positions - positions)
                      + c2 * r2 * (best_positions[leader] - positions))
        velocities = np.clip(velocities, -np.asarray(vel_max), vel_max)
        positions = np.clip(positions + velocities, low, high)
        costs = np.asarray(cost(positions), dtype=np.float64)
        better = costs < best_costs
        best_positions[better] = positions[better]
        best_costs[better] = costs[better]
        leader = int(np.argmin(best_costs))
        curve.append(best_costs[leader])
    return SwarmResult(best=best_positions[leader].copy(), best_cost=float(best_costs[leader]), curve=np.array(curve))
