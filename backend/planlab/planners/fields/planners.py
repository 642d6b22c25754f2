"""APF and APF tuned by PSO as registered planners (space ``continuous``, point and disc robots).

Paper: *Path Planning in Static and Dynamic Environments* (``path-planning-static-dynamic-
environments``), section 12.9; the readings chosen are in :mod:`.apf` and :mod:`.apf_pso`.
``step`` defaults to the map's diagonal / 400.  A run that stops in a local minimum is
``found: false`` with the reason ``"local minimum at (x, y)"`` and its partial path in
``extra.partial_path``.
"""

from __future__ import annotations

import time

from pydantic import Field

from ...core.workspace import Workspace
from .._continuous import ROBOTS, SPACE, default_step, result_of, xy
from ..registry import PlannerParams, PlannerSpec, register
from .apf import DEFAULT_D0, DEFAULT_K_A, DEFAULT_K_REP, DEFAULT_MAX_STEPS, DEFAULT_N, DEFAULT_WINDOW, FieldFactors, descend
from .apf_pso import DEFAULT_ITERATIONS, DEFAULT_PARTICLES, apf_pso

PAPER = "path-planning-static-dynamic-environments"
FAMILY = "fields"


class FieldParams(PlannerParams):
    d0: float = Field(DEFAULT_D0, gt=0.0, le=1e6, description="Influence distance of the repulsion (from the grown obstacle).")
    n: float = Field(DEFAULT_N, ge=0.0, le=10.0, description="Exponent of the goal distance in the repulsion (eq. 12.9).")
    step: float | None = Field(None, gt=0.0, le=1e6, description="Length of one descent step; default the map's diagonal / 400.")
    max_steps: int = Field(DEFAULT_MAX_STEPS, ge=1, le=1_000_000, description="Steps before the run gives up.")


class ApfParams(FieldParams):
    k_a: float = Field(DEFAULT_K_A, gt=0.0, le=1e6, description="Attractive factor k_a (eq. 12.6).")
    k_rep: float = Field(DEFAULT_K_REP, ge=0.0, le=1e6, description="Repulsive factor K_rep (eq. 12.9).")
    window: int = Field(DEFAULT_WINDOW, ge=2, le=100_000, description="Steps over which no progress is a local minimum.")


class ApfPsoParams(FieldParams):
    particles: int = Field(DEFAULT_PARTICLES, ge=2, le=200, description="Particles of the swarm.")
    iterations: int = Field(DEFAULT_ITERATIONS, ge=1, le=500, description="PSO iterations.")
    seed: int = Field(0, ge=0, le=2**31 - 1, description="Seed of the swarm.")


def _finish(planner_id, outcome, started, extra):
    metrics = {"steps": outcome.steps, "min_clearance": round(outcome.min_clearance, 9)}
    if not outcome.found:
        extra["partial_path"] = outcome.path.round(9).tolist()
    if outcome.local_minimum is not None:
        extra["local_minimum"] = [round(float(v), 9) for v in outcome.local_minimum]
    return result_of(planner_id, outcome.found, outcome.reason, outcome.path, started, expanded=outcome.steps,
                     metrics=metrics, extra=extra)


def plan_apf(problem, space: Workspace, params: ApfParams, prepared=None):
    started = time.perf_counter()
    factors = FieldFactors(params.k_a, params.k_rep, params.d0, params.n)
    outcome = descend(space, xy(problem.start), xy(problem.goal), factors, step=default_step(space, params.step),
                      max_steps=params.max_steps, window=params.window)
    return _finish("apf", outcome, started, {"factors": {"k_a": params.k_a, "k_rep": params.k_rep}})


def plan_apf_pso(problem, space: Workspace, params: ApfPsoParams, prepared=None):
    started = time.perf_counter()
    tuned = apf_pso(space.obstacles, space.bounds, xy(problem.start), xy(problem.goal), radius=space.radius,
                    d0=params.d0, n=params.n, step=default_step(space, params.step), max_steps=params.max_steps,
                    particles=params.particles, iterations=params.iterations, seed=params.seed)
    extra = {"factors": {"k_a": tuned.k_a, "k_rep": tuned.k_rep}, "cost_curve": [round(float(c), 9) for c in tuned.cost_curve],
             "default_cost": tuned.default_cost, "evaluations": tuned.evaluations}
    return _finish("apf_pso", tuned.result, started, extra)


register(PlannerSpec(id="apf", title="Artificial potential field (APF)", paper=PAPER, section="12.9", robot_kinds=ROBOTS,
                     optimises="reaching the goal by steepest descent; local minima reported", params_model=ApfParams,
                     plan=plan_apf, family=FAMILY, group="apf", space=SPACE, metrics=("steps", "min_clearance")))
register(PlannerSpec(id="apf_pso", title="APF with PSO-tuned factors (APF-PSO)", paper=PAPER, section="12.9 (ten steps)",
                     robot_kinds=ROBOTS, optimises="path length over (k_a, K_rep), subject to reaching the goal",
                     params_model=ApfPsoParams, plan=plan_apf_pso, family=FAMILY, group="apf_pso", space=SPACE,
                     metrics=("steps", "min_clearance")))
