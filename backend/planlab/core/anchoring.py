"""Anchoring: how an asked start or goal meets a lattice, by verified connecting moves.

The lattice planners search between voxels; a query may ask for any free
configuration.  The start's anchor is the voxel whose cell holds it, at the nearest
θ-layer; its path begins with the connecting moves from the asked start to that
voxel's centre: a translation at the asked θ, then a rotation to the layer (or the
rotation first when the translation collides).  When both orders collide, or the
voxel is blocked, the neighbouring cells and the other nearest layer are tried,
nearest first; when none connects, the query is refused with the reason (which
obstacle the nearest connection hits).  The goal likewise, in reverse.  The
connecting moves are checked by the verifier (exact), are ``"connect"`` segments of
the path, count in its length and rotation, and not in its reconfigurations (the
paper counts direction changes of the box on the grid).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .cspace import CSpace
from .lattice import VOXEL
from .result import PlanResult, Segment
from .verify import PathVerifier

Configuration = tuple[float, float, float]


@dataclass
class Connection:
    """How a query's asked start and goal meet the grid (see the module docstring)."""

    start_moves: list[Configuration] = field(default_factory=list)  # asked start ... start voxel centre
    goal_moves: list[Configuration] = field(default_factory=list)  # goal voxel centre ... asked goal
    reason: str | None = None  # why the query cannot be connected; None when it can
    start_voxel: tuple[int, int, int] | None = None  # the anchors ``(k, j, i)``
    goal_voxel: tuple[int, int, int] | None = None


def anchor(space: CSpace, start: Configuration, goal: Configuration, verifier: PathVerifier) -> Connection:
    """Choose the start and goal voxels of a query on ``space`` and the verified moves to them."""
    connection = Connection()
    for name, asked in (("start", start), ("goal", goal)):
        found = _connect(space, asked, verifier)
        if isinstance(found, str):
            connection.reason = f"the {name} {_fmt(asked)} cannot be connected to the grid: {found}"
            return connection
        voxel, moves = found
        setattr(connection, f"{name}_voxel", voxel)
        if name == "start":
            connection.start_moves = moves
        else:
            connection.goal_moves = moves[::-1]
    return connection


def _connect(space: CSpace, asked: Configuration, verifier: PathVerifier):
    """``(voxel, [asked, ..., centre])`` for the nearest voxel that connects, else the reason."""
    grid = space.grid
    k0, j0, i0 = grid.voxel_of(asked)
    offset = ((asked[2] % 360.0) / grid.theta_step_deg - k0 + grid.nt / 2) % grid.nt - grid.nt / 2  # in layers, wrapped
    other = (k0 + (1 if offset > 0 else -1)) % grid.nt  # the other layer next to the asked θ
    candidates = []
    for k in dict.fromkeys((k0, other)):
        for j in range(max(j0 - 1, 0), min(j0 + 2, grid.ny)):
            for i in range(max(i0 - 1, 0), min(i0 + 2, grid.nx)):
                x, y, theta = grid.configuration_of((k, j, i))
                turn = abs((theta - asked[2] + 180.0) % 360.0 - 180.0)
                # nearest first; ties (a point on a cell's corner) to the cell that holds the point
                distance = round(math.hypot(x - asked[0], y - asked[1]), 9)
                candidates.append((distance, round(turn, 9), (k, j, i) != (k0, j0, i0), (k, j, i)))
    candidates.sort()
    blocked = hit = None  # the nearest failure of each kind, for the reason
    for *_, voxel in candidates:
        if space.bits[voxel] & VOXEL:
            blocked = blocked or f"its voxel {list(voxel)} is blocked at resolution {grid.resolution:g}"
            continue
        centre = grid.configuration_of(voxel)
        orders = ([asked, (centre[0], centre[1], asked[2]), centre], [asked, (asked[0], asked[1], centre[2]), centre])
        for moves in orders:
            moves = _without_repeats(moves)
            if len(moves) == 1:
                return voxel, []
            check = verifier.verify(moves)
            if check.ok:
                return voxel, moves
            hit = hit or f"the move to the nearest free centre {_fmt(centre)} (voxel {list(voxel)}) hits {check.failure['hits']}"
    return "; ".join(filter(None, (blocked, hit))) + "; try a finer grid or move it away from the obstacle"


def _without_repeats(moves: list[Configuration]) -> list[Configuration]:
    out = [moves[0]]
    for q in moves[1:]:
        if any(abs(a - b) > 1e-9 for a, b in zip(q, out[-1])):
            out.append(q)
    return out


def _fmt(configuration) -> str:
    x, y, theta = configuration
    return f"({x:g}, {y:g}, {theta:g}°)"


def connected(result: PlanResult, connection: Connection) -> PlanResult:
    """``result`` with the connecting moves before and after its grid path."""
    if not result.found or not (connection.start_moves or connection.goal_moves):
        return result
    before = [_connect_segment(a, b) for a, b in zip(connection.start_moves, connection.start_moves[1:])]
    after = [_connect_segment(a, b) for a, b in zip(connection.goal_moves, connection.goal_moves[1:])]
    head = [list(q) for q in connection.start_moves[:-1]]
    tail = [list(q) for q in connection.goal_moves[1:]]
    result.path = head + result.path + tail
    result.segments = before + result.segments + after
    for segment in before + after:
        a, b = segment.start, segment.end
        result.metrics.length += math.hypot(b[0] - a[0], b[1] - a[1])
        result.metrics.rotation_deg += abs((b[2] - a[2] + 180.0) % 360.0 - 180.0)
    result.metrics.length = round(result.metrics.length, 9)
    result.metrics.rotation_deg = round(result.metrics.rotation_deg, 9)
    return result


def _connect_segment(a: Configuration, b: Configuration) -> Segment:
    return Segment.model_construct(direction="connect", moves=1, start=[round(v, 9) for v in a], end=[round(v, 9) for v in b])
