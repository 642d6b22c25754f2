"""APF based on PSO: particle swarm optimisation of the field's factors (k_a, K_rep).

Paper: *Path Planning in Static and Dynamic Environments* (``../shared/papers/
path-planning-static-dynamic-environments.txt``), section 12.9.1.1, its ten steps and
eqs. (12.20)-(12.23), with the PSO of section 12.7 (eqs. 12.3-12.4).  Each particle is a
pair of factors; each evaluation runs the APF of :mod:`.apf` with them and costs the
path it finds.  The steps, as implemented:

1. PSO parameters (``particles``, ``iterations``, ``inertia``, ``c1``, ``c2``) and the
   factors' ranges ``k_a_range``, ``k_rep_range``;
2. the initial factors drawn uniformly in their ranges (seeded ``rng``);
3. one APF run per particle, costed;
4. personal bests (``pbest``) and the swarm's best (``gbest``) set from those costs;
5. (steps 2-4 for every particle);
6. velocities and positions updated by (12.20)-(12.23), one equation pair per factor;
7. APF run again with the updated factors and costed;
8. personal and global bests updated;
9. steps 6-8 repeated for ``iterations`` iterations;
10. the path of the global best factors is the result.

Readings chosen where the chapter is vague:

* **Cost**: the path length (the chapter's objective, "the shortest path") when the
  run reaches the goal; a run that does not (local minimum, blocked, step cap) costs
  ``FAIL_PENALTY`` × the bounds' diagonal plus its final distance to the goal, so
  failures rank below every success and among themselves by how close they came.
* **Defaults included**: particle 0 starts at the default factors (``DEFAULT_K_A``,
  ``DEFAULT_K_REP`` of :mod:`.apf`, inside the ranges), so the tuned path is never worse
  than the default one; ``include_defaults=False`` draws every particle at random, as
  the chapter's step 2 does.
* **Velocities** start at zero and are clamped to ``velocity_fraction`` × each range
  (the chapter's ``vel_max = k · pos_max``); positions are clipped to the ranges.
* The other field parameters (``d0``, ``n``, ``bias``, ``step``) are fixed during the
  search and passed through.
* ``cost_curve[k]`` is the global best cost after iteration ``k`` (``k = 0``: the
  initial swarm), non-increasing.

>>> from shapely.geometry import box
>>> tuned = apf_pso([box(4, 3, 6, 5)], (0, 0, 10, 10), (1, 6), (9, 5), radius=0.2, particles=4, iterations=3)
>>> tuned.result.found, len(tuned.cost_curve), bool(tuned.cost_curve[-1] <= tuned.default_cost)
(True, 4, True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...core.swarm import DEFAULT_C1, DEFAULT_C2, DEFAULT_INERTIA, particle_swarm
from ...core.workspace import Workspace
from .apf import (DEFAULT_D0, DEFAULT_K_A, DEFAULT_K_REP, DEFAULT_MAX_STEPS, DEFAULT_N, DEFAULT_STEP, ApfResult,
                  FieldFactors, descend)

DEFAULT_PARTICLES = 12
DEFAULT_ITERATIONS = 15
DEFAULT_VELOCITY_FRACTION = 0.2
DEFAULT_K_A_RANGE = (0.1, 5.0)
DEFAULT_K_REP_RANGE = (0.0001, 1.0)
#: A failed run costs this many bounds' diagonals plus its distance left to the goal.
FAIL_PENALTY = 100.0


@dataclass(frozen=True)
class ApfPsoResult:
    """What :func:`apf_pso` reports."""

    k_a: float
    k_rep: float
    #: The APF run with the tuned factors (its path, length, reason...).
    result: ApfResult
    #: Best cost after the initial swarm and after each iteration.
    cost_curve: np.ndarray
    #: Cost of the run with the default factors (``None`` when they were not included).
    default_cost: float | None
    evaluations: int


def run_cost(result: ApfResult, goal, diagonal: float) -> float:
    """The swarm's cost of one APF run: its length when it reached the goal, else a penalty."""
    if result.found:
        return result.length
    return FAIL_PENALTY * diagonal + float(np.hypot(*(result.path[-1] - np.asarray(goal, dtype=float)[:2])))


def apf_pso(obstacles, bounds, start, goal, *, radius: float = 0.0, d0: float = DEFAULT_D0, n: float = DEFAULT_N,
            bias: tuple[float, float] = (0.0, 0.0), step: float = DEFAULT_STEP, max_steps: int = DEFAULT_MAX_STEPS,
            k_a_range: tuple[float, float] = DEFAULT_K_A_RANGE, k_rep_range: tuple[float, float] = DEFAULT_K_REP_RANGE,
            particles: int = DEFAULT_PARTICLES, iterations: int = DEFAULT_ITERATIONS, inertia: float = DEFAULT_INERTIA,
            c1: float = DEFAULT_C1, c2: float = DEFAULT_C2, velocity_fraction: float = DEFAULT_VELOCITY_FRACTION,
            include_defaults: bool = True, seed: int = 0) -> ApfPsoResult:
    """Tune (k_a, K_rep) by PSO for the shortest APF path from ``start`` to ``goal`` (see the module docstring)."""
    ranges = np.array([k_a_range, k_rep_range], dtype=float)
    if not (np.all(ranges[:, 1] >= ranges[:, 0]) and ranges[0, 0] > 0 and ranges[1, 0] >= 0):
        raise ValueError(f"bad ranges: k_a {k_a_range}, k_rep {k_rep_range}")
    ws = Workspace(tuple(obstacles), tuple(bounds), radius)
    rng = np.random.default_rng(seed)

    def run(factors: np.ndarray) -> ApfResult:
        return descend(ws, start, goal, FieldFactors(factors[0], factors[1], d0, n, tuple(bias)), step=step,
                       max_steps=max_steps, verify=False)

    # steps 1-2: ranges and the initial swarm
    low, high = ranges[:, 0], ranges[:, 1]
    positions = rng.uniform(low, high, size=(particles, 2))
    if include_defaults:
        positions[0] = np.clip([DEFAULT_K_A, DEFAULT_K_REP], low, high)
    # steps 3-5: an APF run per particle, costed; steps 6-9: moved by (12.20)-(12.23), run, costed, best kept
    swarm = particle_swarm(lambda swarm: np.array([run_cost(run(p), goal, ws.diagonal) for p in swarm]), positions,
                           low=low, high=high, vel_max=velocity_fraction * (high - low), iterations=iterations,
                           rng=rng, inertia=inertia, c1=c1, c2=c2)
    default_cost = run_cost(run(positions[0]), goal, ws.diagonal) if include_defaults else None
    # step 10: the best factors' path, verified
    k_a, k_rep = (float(v) for v in swarm.best)
    result = descend(ws, start, goal, FieldFactors(k_a, k_rep, d0, n, tuple(bias)), step=step, max_steps=max_steps)
    return ApfPsoResult(k_a=k_a, k_rep=k_rep, result=result, cost_curve=swarm.curve, default_cost=default_cost,
                        evaluations=particles * (iterations + 1))
