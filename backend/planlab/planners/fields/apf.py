"""Artificial potential field (APF): steepest descent on attractive + repulsive potentials.

Paper: *Path Planning in Static and Dynamic Environments* (``../shared/papers/
path-planning-static-dynamic-environments.txt``), section 12.9.1, eqs. (12.6)-(12.13),
and the force modification of 12.9.1.1, eqs. (12.18)-(12.19).

The potentials, as the chapter writes them, with ``g = d(q, q_goal)`` and, for each
obstacle ``i``, ``d_i = d(q, q_obs,i)`` measured to the obstacle *grown by the robot's
radius* (distance to the raw polygon less the radius):

* attractive (12.6): ``U_att(q) = ½ k_a g²``, force (12.7) ``F_att = -k_a (q - q_goal)``;
* repulsive (12.8)-(12.9): ``U_rep = Σ_i U_rep,i`` with
  ``U_rep,i(q) = ½ K_rep (1/d_i - 1/d0)² gⁿ`` when ``d_i < d0``, else 0;
* total (12.11)-(12.13): ``U = U_att + U_rep``, ``F = -∇U``.

Readings chosen where the chapter is vague:

* **Repulsive force.** Eq. (12.10) prints ``K_rep (1/d - 1/d0) (q - q_obs) / d³``, the
  gradient of (12.9) without its ``gⁿ`` factor.  Here ``F_rep`` is the exact ``-∇U_rep``
  of (12.9): ``K_rep (1/d_i - 1/d0) gⁿ / d_i² ∇d_i - (n/2) K_rep (1/d_i - 1/d0)² gⁿ⁻¹ ∇g``
  (a push away from the obstacle and a pull toward the goal), which *is* (12.10) for
  ``n = 0``; ``∇d_i`` is the unit vector from the obstacle's nearest point.  The default
  ``n = 2`` makes the repulsion vanish at the goal, so a goal near an obstacle is
  reachable; ``n = 0`` is the classic field.
* **Bias.** Eqs. (12.18)-(12.19) add constants (-0.75 to F_x, +0.5 to F_y) "found by
  trial and error ... appropriate to specific cases"; ``bias=(0, 0)`` by default,
  ``bias=(-0.75, 0.5)`` reproduces them (a constant force, potential ``-bias·q``).
* **Descent.** The chapter's "steepest descent" along ``F = -∇U``, with a backtracking
  line search: each step moves a length ``h ≤ step`` along ``F / |F|``, the first of
  ``h0, h0/2, h0/4, ...`` (``h0 = min(step, 2 × the last step)``, at most ``max_halvings``
  halvings) that (i) lowers U by at least ``ARMIJO · h · |F|`` (Armijo's sufficient
  decrease; U's slope along ``F / |F|`` is ``-|F|``), (ii) does not pass the minimum of U
  along its line (the force at the new point still has a component ``≥ 0`` along ``F``),
  and (iii) is collision-free.  So U decreases strictly along the path.  In open space
  every step is the full ``step`` along ``F / |F|`` (the fixed normalised step of eqs.
  15-16 of the survey); where the field is stiff, in front of a face where the
  attraction and the repulsion nearly cancel across it, the steps shorten with the force
  and the robot slides along the face and round its corner.  (A fixed-length step there
  oscillates across the line where the normal components cancel, the small component
  along the face is swamped, and a test on positions alone took the oscillation for a
  local minimum in front of a convex pillar.)  Within ``step`` of the goal the robot
  moves onto it when that segment is free.  The chapter's grid of forces is used only
  for the heat map (:func:`potential_field`); the descent evaluates the field where the
  robot is.
* **Collisions.** Each step's segment is checked exactly (distance ≥ radius), and so is
  each probe below.  The bounds are walls for this check but not repulsive (the
  chapter's potential has only obstacles).
* **Stuck, then a local minimum or a saddle.** The descent is stuck when no trial step
  passes (i)-(iii) (or ``|F| < MIN_FORCE``), or when U fell by less than
  ``stall_decrease`` (default ``½ · k_a · step²``, the attraction's rise one step from its
  minimum) over the last ``window`` steps.  Stuck is not yet a minimum: the ``PROBES``
  points at distance ``step`` around the robot are tried, and when one has a lower U and
  a free segment the robot moves to the lowest of them (one step of length ``step``) and
  the descent goes on, its window restarted.  That is a saddle: for instance a goal on
  the normal at the end of a face, where the robot slides along the face and the flow
  converges to the stationary point on the corner's normal line (a saddle of U: lower
  beyond the corner), or a head-on approach to a vertex.  Otherwise the run stops with
  "local minimum at (x, y)", (x, y) the robot's position: a minimum of U at the
  resolution ``step``.  U only decreases, so this cannot cycle.  When every trial along
  the force collided (the robot pressed against the bounds, or ``K_rep = 0``) and no
  probe is lower, the reason is "blocked at (x, y)".
* **Minima of convex obstacles.** Not every stop in front of a convex obstacle is a
  numerical artefact.  At a stationary point (``bias = 0``) the goal lies on the line
  through the robot and its nearest obstacle point, beyond the obstacle.  With the goal
  *behind a flat face* (its foot on the face, between the face's ends), the point on
  that foot's normal where the repulsion balances the attraction is a strict local
  minimum of (12.6) + (12.9): the distance to the face is constant along it, so U
  curves up along the face (the chapter's potential is not a navigation function).
  Facing a vertex, moving round the vertex keeps the distance to it and shortens the
  distance to the goal, so U falls: a saddle, which the probes step off.  So a goal
  whose foot falls outside every face it lies behind leaves a single convex obstacle no
  minimum but the goal (the bounds aside).  The U-trap's cup is the classic non-convex
  minimum.
* ``max_steps`` caps a run ("step cap reached").

>>> from shapely.geometry import box
>>> result = apf([box(4, 3, 6, 5)], (0, 0, 10, 10), (1, 6), (9, 5), radius=0.2)
>>> result.found, result.reason, result.collision_free
(True, 'reached the goal', True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ...core.workspace import Workspace, nearest_on_polygon, path_length, segment_clearance

#: Defaults of the field's factors: k_a, K_rep, influence distance d0, exponent n of (12.9).
DEFAULT_K_A = 1.0
DEFAULT_K_REP = 0.01
DEFAULT_D0 = 1.0
DEFAULT_N = 2
#: Default step of the descent (world units) and cap on steps.
DEFAULT_STEP = 0.05
DEFAULT_MAX_STEPS = 20_000
#: Steps of the stall window; halvings of the line search's trial step before giving up on a step.
DEFAULT_WINDOW = 100
DEFAULT_MAX_HALVINGS = 30
#: Sufficient-decrease factor of the Armijo line search: a step of length h along F/|F| must lower U by ARMIJO·h·|F|.
ARMIJO = 1e-4
#: Points on the circle of radius ``step`` probed when the descent is stuck (a minimum has none lower).
PROBES = 32
#: A force weaker than this is a (numerically exact) stationary point.
MIN_FORCE = 1e-12

_REACHED, _FLAT, _STALLED, _BLOCKED, _CAPPED = 0, 1, 2, 3, 4


@dataclass(frozen=True)
class FieldFactors:
    """The field's parameters (the chapter's k_a, K_rep, d0, n and the bias of 12.18-12.19)."""

    k_a: float = DEFAULT_K_A
    k_rep: float = DEFAULT_K_REP
    d0: float = DEFAULT_D0
    n: float = DEFAULT_N
    bias: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self):
        if not (self.k_a > 0 and self.k_rep >= 0 and self.d0 > 0 and self.n >= 0):
            raise ValueError(f"need k_a > 0, k_rep >= 0, d0 > 0, n >= 0: {self}")

    def array(self) -> np.ndarray:
        return np.array([self.k_a, self.k_rep, self.d0, self.n, self.bias[0], self.bias[1]], dtype=np.float64)


@dataclass(frozen=True)
class ApfResult:
    """What :func:`apf` reports."""

    found: bool
    #: "reached the goal", "local minimum at (x, y)", "blocked at (x, y) ..." or "step cap reached (N steps)".
    reason: str
    path: np.ndarray
    length: float
    steps: int
    #: Where the descent got stuck, when it did.
    local_minimum: tuple[float, float] | None
    factors: FieldFactors
    collision_free: bool
    min_clearance: float


@dataclass(frozen=True)
class PotentialGrid:
    """The potential ``U`` sampled at cell centres: ``potential[j, i]`` at ``(x[i], y[j])``; NaN in collision."""

    x: np.ndarray
    y: np.ndarray
    potential: np.ndarray


def apf(obstacles, bounds, start, goal, *, radius: float = 0.0, k_a: float = DEFAULT_K_A,
        k_rep: float = DEFAULT_K_REP, d0: float = DEFAULT_D0, n: float = DEFAULT_N,
        bias: tuple[float, float] = (0.0, 0.0), step: float = DEFAULT_STEP, max_steps: int = DEFAULT_MAX_STEPS,
        window: int = DEFAULT_WINDOW, stall_decrease: float | None = None,
        max_halvings: int = DEFAULT_MAX_HALVINGS) -> ApfResult:
    """Descend the potential field from ``start`` to ``goal`` (see the module docstring).

    ``obstacles`` are raw shapely polygons, ``bounds`` ``(x0, y0, x1, y1)``, the robot a
    disc of ``radius``.
    """
    ws = Workspace(tuple(obstacles), tuple(bounds), radius)
    return descend(ws, start, goal, FieldFactors(k_a, k_rep, d0, n, tuple(bias)), step=step, max_steps=max_steps,
                   window=window, stall_decrease=stall_decrease, max_halvings=max_halvings)


def descend(ws: Workspace, start, goal, factors: FieldFactors, *, step: float = DEFAULT_STEP,
            max_steps: int = DEFAULT_MAX_STEPS, window: int = DEFAULT_WINDOW, stall_decrease: float | None = None,
            max_halvings: int = DEFAULT_MAX_HALVINGS, verify: bool = True) -> ApfResult:
    """:func:`apf` on a prepared :class:`Workspace` (what the PSO tuner calls many times).

    With ``verify=False`` the shapely check is skipped (``collision_free`` is then the
    kernels' own verdict, every step having been checked).
    """
    start = np.asarray(start, dtype=np.float64)[:2]
    goal = np.asarray(goal, dtype=np.float64)[:2]
    if not (step > 0 and window >= 2 and max_steps >= 1 and max_halvings >= 0):
        raise ValueError("need step > 0, window >= 2, max_steps >= 1 and max_halvings >= 0")
    if stall_decrease is not None and not stall_decrease >= 0:
        raise ValueError(f"need stall_decrease >= 0, got {stall_decrease}")
    for name, point in (("start", start), ("goal", goal)):
        if not ws.point_free(point):
            raise ValueError(f"the {name} {tuple(point)} is in collision (radius {ws.radius:g})")
    decrease = 0.5 * factors.k_a * step**2 if stall_decrease is None else float(stall_decrease)
    path, count, status, where = _descend(start, goal, *ws.kernel_args, factors.array(), float(step), int(max_steps),
                                          int(window), decrease, int(max_halvings), PROBES)
    path = path[:count].copy()
    at = f"({where[0]:.4g}, {where[1]:.4g})"
    reason = {_REACHED: "reached the goal", _FLAT: f"local minimum at {at}", _STALLED: f"local minimum at {at}",
              _BLOCKED: f"blocked at {at}: every step along the force collides",
              _CAPPED: f"step cap reached ({max_steps} steps)"}[status]
    minimum = (float(where[0]), float(where[1])) if status in (_FLAT, _STALLED) else None
    if verify:
        check = ws.check(path)
        free, clearance = check.collision_free, check.min_clearance
    else:
        clearances = ws.segment_clearances(path) if len(path) > 1 else ws.clearance(path)
        free, clearance = True, float(clearances.min())
    return ApfResult(found=status == _REACHED, reason=reason, path=path, length=path_length(path), steps=len(path) - 1,
                     local_minimum=minimum, factors=factors, collision_free=free, min_clearance=clearance)


def potential_field(obstacles, bounds, goal, *, radius: float = 0.0, k_a: float = DEFAULT_K_A,
                    k_rep: float = DEFAULT_K_REP, d0: float = DEFAULT_D0, n: float = DEFAULT_N,
                    bias: tuple[float, float] = (0.0, 0.0), cells: int = 200) -> PotentialGrid:
    """The total potential ``U`` (12.11) on a grid of about ``cells`` cells along the longer side.

    >>> from shapely.geometry import box
    >>> grid = potential_field([box(4, 4, 6, 6)], (0, 0, 10, 10), (9.25, 9.25), cells=20)
    >>> grid.potential.shape, bool(np.isnan(grid.potential[10, 10])), float(grid.potential[18, 18])
    ((20, 20), True, 0.0)
    """
    ws = Workspace(tuple(obstacles), tuple(bounds), radius)
    x0, y0, x1, y1 = ws.bounds
    size = max(x1 - x0, y1 - y0) / max(1, int(cells))
    x = x0 + size * (np.arange(max(1, round((x1 - x0) / size))) + 0.5)
    y = y0 + size * (np.arange(max(1, round((y1 - y0) / size))) + 0.5)
    factors = FieldFactors(k_a, k_rep, d0, n, tuple(bias))
    values = _potential_grid(x, y, np.asarray(goal, dtype=np.float64)[:2], *ws.kernel_args, factors.array())
    return PotentialGrid(x=x, y=y, potential=values)


# --------------------------------------------------------------------------- kernels


@njit(cache=True)
def _field(px, py, gx, gy, vertices, offsets, radius, factors, want_potential):
    """Force ``-∇U`` at p, and U when asked (inf in collision)."""
    k_a, k_rep, d0, n, bias_x, bias_y = factors[0], factors[1], factors[2], factors[3], factors[4], factors[5]
    dx = px - gx
    dy = py - gy
    g = math.sqrt(dx * dx + dy * dy)
    fx = -k_a * dx + bias_x
    fy = -k_a * dy + bias_y
    potential = 0.5 * k_a * g * g - bias_x * px - bias_y * py if want_potential else 0.0
    for k in range(offsets.shape[0] - 1):
        distance, qx, qy = nearest_on_polygon(px, py, vertices, offsets[k], offsets[k + 1])
        d = distance - radius
        if d >= d0:
            continue
        if d <= 0.0:
            return 0.0, 0.0, np.inf
        w = 1.0 / d - 1.0 / d0
        gn = g ** n
        push = k_rep * w * gn / (d * d) / distance
        fx += push * (px - qx)
        fy += push * (py - qy)
        if n != 0.0 and g > 0.0:
            pull = 0.5 * n * k_rep * w * w * g ** (n - 1.0) / g
            fx -= pull * dx
            fy -= pull * dy
        if want_potential:
            potential += 0.5 * k_rep * w * w * gn
    return fx, fy, potential


@njit(cache=True)
def _probe(px, py, u, gx, gy, vertices, offsets, boxes, radius, bounds, factors, step, probes):
    """The lowest of ``probes`` points at distance ``step`` around p with U below U(p) and a free segment from p.

    Returns ``(found, qx, qy, fx, fy, U)`` (the force and potential at that point).
    """
    best = u - 1e-12 * max(1.0, abs(u))
    found = False
    bx, by, bfx, bfy, bu = px, py, 0.0, 0.0, u
    for k in range(probes):
        angle = 2.0 * math.pi * k / probes
        qx = px + step * math.cos(angle)
        qy = py + step * math.sin(angle)
        fx, fy, potential = _field(qx, qy, gx, gy, vertices, offsets, radius, factors, True)
        if potential < best and segment_clearance(px, py, qx, qy, vertices, offsets, boxes, radius, bounds) >= -1e-9:
            found = True
            best = potential
            bx, by, bfx, bfy, bu = qx, qy, fx, fy, potential
    return found, bx, by, bfx, bfy, bu


@njit(cache=True)
def _descend(start, goal, vertices, offsets, boxes, radius, bounds, factors, step, max_steps, window, decrease,
             halvings, probes):
    path = np.empty((max_steps + 2, 2))
    potentials = np.empty(max_steps + 2)
    path[0, 0] = start[0]
    path[0, 1] = start[1]
    count = 1
    where = np.zeros(2)
    px, py = start[0], start[1]
    gx, gy = goal[0], goal[1]
    tolerance = -1e-9
    fx, fy, u = _field(px, py, gx, gy, vertices, offsets, radius, factors, True)
    potentials[0] = u
    qx, qy, qfx, qfy, qu = px, py, fx, fy, u
    status = _FLAT
    length = step  # the last accepted step's length: the next line search starts at twice it (capped at step)
    since = 0  # the stall window counts from here (the start, or the last probe step)
    for _ in range(max_steps):
        if math.hypot(px - gx, py - gy) <= step:
            if segment_clearance(px, py, gx, gy, vertices, offsets, boxes, radius, bounds) >= tolerance:
                path[count, 0] = gx
                path[count, 1] = gy
                return path, count + 1, _REACHED, where
        moved = False
        if count - 1 - since >= window and potentials[count - 1 - window] - u < decrease:
            status = _STALLED  # too little descent over the window
        else:
            norm = math.hypot(fx, fy)
            collided = norm >= MIN_FORCE  # every trial along the force collided
            if norm >= MIN_FORCE:
                h = min(step, 2.0 * length)
                for _ in range(halvings + 1):
                    qx = px + h * fx / norm
                    qy = py + h * fy / norm
                    qfx, qfy, qu = _field(qx, qy, gx, gy, vertices, offsets, radius, factors, True)
                    # sufficient decrease (Armijo), and not past the minimum of U along the line (no chatter)
                    if qu <= u - ARMIJO * h * norm and qfx * fx + qfy * fy >= 0.0:
                        if segment_clearance(px, py, qx, qy, vertices, offsets, boxes, radius, bounds) >= tolerance:
                            moved = True
                            break
                    elif qu < np.inf:
                        collided = False
                    h *= 0.5
            if moved:
                length = h
            else:
                status = _BLOCKED if collided else _FLAT
        if not moved:
            # stuck: a local minimum only if no point a step away is lower (else a saddle: step off it)
            found, qx, qy, qfx, qfy, qu = _probe(px, py, u, gx, gy, vertices, offsets, boxes, radius, bounds,
                                                 factors, step, probes)
            if not found:
                where[0] = px
                where[1] = py
                return path, count, status, where
            since = count
            length = step
        px, py, fx, fy, u = qx, qy, qfx, qfy, qu
        path[count, 0] = px
        path[count, 1] = py
        potentials[count] = u
        count += 1
    return path, count, _CAPPED, where


@njit(cache=True)
def _potential_grid(xs, ys, goal, vertices, offsets, boxes, radius, bounds, factors):
    out = np.empty((ys.shape[0], xs.shape[0]))
    for j in range(ys.shape[0]):
        for i in range(xs.shape[0]):
            x, y = xs[i], ys[j]
            inside = bounds[0] + radius <= x <= bounds[2] - radius and bounds[1] + radius <= y <= bounds[3] - radius
            _, _, potential = _field(x, y, goal[0], goal[1], vertices, offsets, radius, factors, True)
            out[j, i] = potential if inside and potential < np.inf else np.nan
    return out
