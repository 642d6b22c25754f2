"""The fast verifier against the reference (the first, buffering verifier) on random paths,
and against exact geometry (shapely distances of exact sweeps, densely sampled turns).

What must hold, for every path in every environment:

* the fast verifier is never more permissive than the reference: its covers contain
  the reference's (same samples, a disc margin instead of an inscribed polygon, a
  rotation allowance at least the reference's sagitta), so "ok" here means "ok" there;
* it is never stricter than the reference beyond the reference's own approximation:
  the reference's inscribed buffers may lose ``margin·(1 - cos(π/128))`` of the
  margin (32 segments per quarter circle, ``3·10⁻⁴·margin``) and about 2 % of the
  sagitta (4 segments per quarter circle) plus the ``Δφ⁴`` gap between the sagitta and
  ``ρ·Δφ²/8``; the fast verifier with every clearance lowered by that (``Relaxed``)
  accepts whatever the reference accepts.

So for each (move, obstacle) ``Relaxed`` hit ⇒ reference hit ⇒ fast hit, which
orders the first failures and makes equal reports of ``Relaxed`` and the fast
verifier the reference's report too.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from planlab.core._verify_reference import ReferenceVerifier
from planlab.core.environment import parse_environment
from planlab.core.geometry import place
from planlab.core.verify import PathVerifier

SIZE = 20.0
#: What the reference's 32-segment margin buffer may lose, as a share of the margin.
MARGIN_LOSS = 1.0 - math.cos(math.pi / 128)
#: What its 4-segment sagitta buffer may lose, as a share of the rotation allowance (1 - cos(π/16) ≈ 0.019, rounded up).
SAGITTA_LOSS = 0.05
ROUNDING = 1e-9


class Relaxed(PathVerifier):
    """The fast verifier with every clearance lowered by what the reference's buffers may lose."""

    def _covers(self, a, b, move):
        sweep = super()._covers(a, b, move)
        loss = self.env.robot.margin * MARGIN_LOSS + SAGITTA_LOSS * (sweep.clearance - self.clearance) + ROUNDING
        return dataclasses.replace(sweep, clearance=np.maximum(sweep.clearance - loss, 0.0))


def star(rng: np.random.Generator, centre, radius: float, convex: bool) -> list[list[float]]:
    """A simple polygon around ``centre``: convex (a regular-ish polygon) or star-shaped (often not convex)."""
    n = int(rng.integers(3, 9))
    # jittered even angles: every gap is below π, so the ring around the centre is simple
    angles = (np.arange(n) + rng.uniform(-0.2, 0.2, n)) * (2 * math.pi / n) + rng.uniform(0, 2 * math.pi)
    radii = np.full(n, radius) if convex else radius * rng.uniform(0.3, 1.0, n)
    return [[float(centre[0] + r * math.cos(a)), float(centre[1] + r * math.sin(a))] for a, r in zip(angles, radii)]


def random_env(rng: np.random.Generator, robot_kind: str, margin: float):
    obstacles = [{"id": f"o{i}", "polygon": star(rng, rng.uniform(0, SIZE, 2), rng.uniform(0.4, 3.0), rng.random() < 0.4)}
                 for i in range(int(rng.integers(1, 6)))]
    if robot_kind == "point":
        robot = {"kind": "point", "margin": margin}
    else:
        footprint = star(rng, (rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3)), rng.uniform(0.6, 2.5), robot_kind == "convex")
        robot = {"kind": "polygon", "footprint": footprint, "margin": margin}
    return parse_environment({"bounds": [0, 0, SIZE, SIZE], "obstacles": obstacles, "robot": robot})


def random_path(rng: np.random.Generator, turns: bool) -> list[list[float]]:
    """Arbitrary configurations: diagonal translations (some split into collinear parts), rotations, both at once."""
    q = [float(rng.uniform(2, SIZE - 2)), float(rng.uniform(2, SIZE - 2)), float(rng.uniform(-180, 180)) if turns else 0.0]
    path = [q]
    for _ in range(int(rng.integers(1, 6))):
        kind = rng.choice(["line", "split", "turn", "both", "still"] if turns else ["line", "split", "still"])
        x, y, theta = path[-1]
        heading, length = rng.uniform(0, 2 * math.pi), rng.uniform(0.0, 8.0)
        if kind == "line":
            path.append([x + length * math.cos(heading), y + length * math.sin(heading), theta])
        elif kind == "split":
            for t in np.sort(rng.uniform(0, 1, 2)).tolist() + [1.0]:
                path.append([x + t * length * math.cos(heading), y + t * length * math.sin(heading), theta])
        elif kind == "turn":
            path.append([x, y, theta + float(rng.uniform(-120, 120))])
        elif kind == "both":
            step = rng.uniform(0, 1.5)
            path.append([x + step * math.cos(heading), y + step * math.sin(heading), theta + float(rng.uniform(-30, 30))])
        else:
            path.append([x, y, theta])
    return path


def first_move(result) -> float:
    return math.inf if result.ok else result.failure["move"]


def check_against_reference(env, path):
    fast, reference, relaxed = (v(env).verify(path) for v in (PathVerifier, ReferenceVerifier, Relaxed))
    assert not fast.ok or reference.ok, (fast.to_json(), reference.to_json())
    assert not reference.ok or relaxed.ok, (reference.to_json(), relaxed.to_json())
    assert first_move(fast) <= first_move(reference) <= first_move(relaxed)
    if fast.to_json() == relaxed.to_json():
        assert reference.to_json() == fast.to_json()
    return fast, reference


@settings(max_examples=70, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**32 - 1), st.sampled_from(["convex", "star"]), st.sampled_from([0.0, 0.3, 0.6, 1.0]))
def test_polygon_robots_agree_with_the_reference(seed, footprint, margin):
    rng = np.random.default_rng(seed)
    check_against_reference(random_env(rng, footprint, margin), random_path(rng, turns=True))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**32 - 1), st.sampled_from([0.0, 0.5, 1.5]))
def test_point_and_disc_robots_agree_with_the_reference(seed, margin):
    rng = np.random.default_rng(seed)
    check_against_reference(random_env(rng, "point", margin), random_path(rng, turns=False))


def test_the_random_cases_are_not_all_alike():
    """Guard on the generators: both verdicts, and failures on obstacles and on the bounds, occur."""
    outcomes = set()
    rng = np.random.default_rng(7)
    for _ in range(60):
        env = random_env(rng, "star", 0.3)
        fast, _ = check_against_reference(env, random_path(rng, turns=True))
        outcomes.add("ok" if fast.ok else ("bounds" if fast.failure["hits"] == "bounds" else "obstacle"))
    assert outcomes == {"ok", "bounds", "obstacle"}


# --------------------------------------------------------------------------- against exact geometry

def oracle_env(rng: np.random.Generator, robot: dict):
    """One obstacle (often not convex) near the middle of a box so large that only the obstacle counts."""
    obstacle = star(rng, rng.uniform(8, 12, 2), rng.uniform(1.0, 3.0), rng.random() < 0.3)
    return obstacle, lambda margin: parse_environment(
        {"bounds": [-100, -100, 120, 120], "obstacles": [{"polygon": obstacle}], "robot": {**robot, "margin": margin}})


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**32 - 1), st.sampled_from(["convex", "point"]), st.booleans())
def test_translations_are_exact(seed, kind, closer):
    """The clearance of a translation is decided to within rounding: 10⁻⁵ either side of it is ok / not ok.

    The oracle is shapely's distance from the obstacle to the hull of the two end poses
    (the exact sweep of a convex footprint; a segment for a point).
    """
    rng = np.random.default_rng(seed)
    footprint = star(rng, (0.0, 0.0), rng.uniform(0.5, 2.0), convex=True)
    robot = {"kind": "point"} if kind == "point" else {"kind": "polygon", "footprint": footprint}
    obstacle, env_for = oracle_env(rng, robot)
    heading, length = rng.uniform(0, 2 * math.pi), rng.uniform(0, 12)
    a = [float(v) for v in (*rng.uniform(0, 20, 2), rng.uniform(-180, 180))]
    b = [a[0] + length * math.cos(heading), a[1] + length * math.sin(heading), a[2]]
    body = shapely.Point(0, 0) if kind == "point" else shapely.Polygon(footprint)
    sweep = shapely.convex_hull(shapely.union(place(body, a), place(body, b)))
    clearance = shapely.distance(sweep, shapely.Polygon(obstacle))
    assume(clearance > 0.01)
    result = PathVerifier(env_for(clearance + (1e-5 if closer else -1e-5))).verify([a, b])
    assert result.ok is not closer, (clearance, result.to_json())


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**32 - 1), st.sampled_from(["convex", "star"]))
def test_rotations_are_conservative_and_tight(seed, kind):
    """A turn (with a translation) fails when the obstacle is within the margin, and passes when
    its clearance exceeds the margin by the samples' slack, ``τ/2 + ρ·Δφ²/8 <= 0.06·margin``.

    The oracle samples the motion densely: with ``N`` poses no footprint point moves more
    than ``step`` between two, so the true clearance is the sampled one less at most ``step/2``.
    """
    rng = np.random.default_rng(seed)
    footprint = star(rng, (rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3)), rng.uniform(0.8, 2.5), kind == "convex")
    obstacle, env_for = oracle_env(rng, {"kind": "polygon", "footprint": footprint})
    heading, length = rng.uniform(0, 2 * math.pi), rng.uniform(0, 1.5)
    a = [float(v) for v in (*rng.uniform(4, 16, 2), rng.uniform(-180, 180))]
    turn = float(rng.uniform(-120, 120))
    b = [a[0] + length * math.cos(heading), a[1] + length * math.sin(heading), a[2] + turn]
    n = 600
    poses = [[a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + turn * t] for t in np.linspace(0, 1, n + 1)]
    body, target = shapely.Polygon(footprint), shapely.Polygon(obstacle)
    sampled = float(shapely.distance(np.array([place(body, q) for q in poses]), target).min())
    radius = float(np.hypot(*np.asarray(footprint).T).max())
    step = (radius * math.radians(abs(turn)) + length) / n
    assume(sampled > 0.1 + step)
    assert not PathVerifier(env_for(sampled + 1e-5)).verify([a, b]).ok
    assert PathVerifier(env_for((sampled - step / 2 - 1e-6) / 1.06)).verify([a, b]).ok
