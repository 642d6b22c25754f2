"""A*RR returns exactly the lexicographic optimum (fewest reconfigurations, then fewest moves).

The optimum is computed here, independently of the kernels, by a plain Dijkstra over
(voxel, direction of the incoming move) states in pure Python (``heapq`` on
``(turns, moves)`` tuples), from the edge semantics of :mod:`planlab.core.lattice`:
the move to the +x, +y or +θ neighbour is free iff its ``EDGE_*`` bit is clear, the
−x, −y, −θ moves use the neighbour's bit, θ wraps, and the first move is free
(:mod:`planlab.planners.box_pushing.astar`: "the cost is lexicographic — first the number of
reconfigurations, then the number of moves as a tie-break").

The maps are small and fixed (drawn by hand, or filled from a seeded generator once at
import, so every run checks the same maps), and *every* ordered (start, goal) pair of
free voxels is checked, so no bug that changes an optimum on these maps can pass by
chance.  The search is run once per goal, backwards, which gives the optimum from
every start at once.
"""

from __future__ import annotations

import heapq

import numpy as np
import pytest

from planlab.planners.box_pushing import astar as box_astar
from planlab.planners.box_pushing import links as box_links
from planlab.core import lattice
from planlab.core.cspace import CSpace
from planlab.core.environment import parse_environment
from planlab.core.grid import Grid
from planlab.core.problem import Problem
from planlab.planners import get_planner
from planlab.planners.box_pushing._query import voxel_query

VOXEL, EDGE_X, EDGE_Y, EDGE_T = 1, 2, 4, 8
EDGE_BIT = {0: EDGE_X, 2: EDGE_Y, 4: EDGE_T}


# --------------------------------------------------------------------------- maps, in pure Python


def bits_from_layers(layers: list[str], blocked_edges=()) -> np.ndarray:
    """``bits[k, j, i]`` from ASCII layers (``#`` blocked; row 0 of the drawing is the top, the
    largest j) and extra edges ``(k, j, i, d)`` (d in 0, 2, 4: +x, +y, +θ) blocked between free
    voxels, as the exact C-space blocks a move whose sweep collides.  Edges to a blocked voxel
    or off the grid are blocked, as :func:`cspace_kernels.close_edges` promises; computed here alone."""
    rows = [[line.strip() for line in layer.strip().splitlines()] for layer in layers]
    nt, ny, nx = len(rows), len(rows[0]), len(rows[0][0])
    bits = np.zeros((nt, ny, nx), dtype=np.uint8)
    for k, layer in enumerate(rows):
        assert len(layer) == ny and all(len(r) == nx for r in layer), "ragged map"
        for r, line in enumerate(layer):
            for i, ch in enumerate(line):
                if ch == "#":
                    bits[k, ny - 1 - r, i] = VOXEL
    return finish_bits(bits, blocked_edges)


def finish_bits(bits: np.ndarray, blocked_edges=()) -> np.ndarray:
    nt, ny, nx = bits.shape
    out = bits.copy()
    for k in range(nt):
        for j in range(ny):
            for i in range(nx):
                v = int(out[k, j, i])
                blocked = bits[k, j, i] & VOXEL
                if blocked or i == nx - 1 or bits[k, j, i + 1] & VOXEL:
                    v |= EDGE_X
                if blocked or j == ny - 1 or bits[k, j + 1, i] & VOXEL:
                    v |= EDGE_Y
                if blocked or nt == 1 or bits[(k + 1) % nt, j, i] & VOXEL:
                    v |= EDGE_T
                out[k, j, i] = v
    for k, j, i, d in blocked_edges:
        out[k, j, i] |= EDGE_BIT[d]
    return out


def moves_of(bits: np.ndarray):
    """Every free move ``(u, d, w)`` of the grid (flat indices), from the edge bits' definition."""
    nt, ny, nx = bits.shape

    def flat(k, j, i):
        return (k * ny + j) * nx + i

    out = []
    for k in range(nt):
        for j in range(ny):
            for i in range(nx):
                b = bits[k, j, i]
                u = flat(k, j, i)
                if not b & EDGE_X:
                    out += [(u, 0, flat(k, j, i + 1)), (flat(k, j, i + 1), 1, u)]
                if not b & EDGE_Y:
                    out += [(u, 2, flat(k, j + 1, i)), (flat(k, j + 1, i), 3, u)]
                if nt > 1 and not b & EDGE_T:
                    up = flat((k + 1) % nt, j, i)
                    out += [(u, 4, up), (up, 5, u)]
    return out


def optimum_to(goal: int, incoming: dict[int, list[tuple[int, int]]]) -> dict[int, tuple[int, int]]:
    """Lexicographic optimum ``(turns, moves)`` from every start to ``goal`` (start != goal).

    Backward Dijkstra over ``C(v, d)``, the cost still to pay at ``v`` entered along ``d``:
    ``C(goal, d) = (0, 0)``; ``C(v, d) = min((0, 1) + C(v+d, d), (1, 0) + S(v))`` where
    ``S(v) = min over free moves e of (0, 1) + C(v+e, e)`` is also the answer for start ``v``
    (the first move is free).  ``incoming[w]``: the moves ``(u, d)`` with ``u --d--> w`` free.
    """
    best: dict = {}
    heap = [((0, 0), ("state", goal, d)) for d in range(6)]
    while heap:
        cost, node = heapq.heappop(heap)
        if node in best:
            continue
        best[node] = cost
        turns, moves = cost
        if node[0] == "state":
            _, w, d = node
            for u, e in incoming.get(w, ()):
                if e != d:  # (w, d) is entered along d only
                    continue
                if ("state", u, d) not in best:  # straight on along d into w
                    heapq.heappush(heap, ((turns, moves + 1), ("state", u, d)))
                if u != goal and ("start", u) not in best:  # u's first move (or its move after a turn) is along d
                    heapq.heappush(heap, ((turns, moves + 1), ("start", u)))
        else:
            _, v = node
            for d in range(6):
                if ("state", v, d) not in best:
                    heapq.heappush(heap, ((turns + 1, moves), ("state", v, d)))
    return {node[1]: cost for node, cost in best.items() if node[0] == "start"}


def path_cost(path, free_moves: set[tuple[int, int, int]]) -> tuple[int, int] | None:
    """(fewest turns, moves) of a voxel sequence over free moves, or None if some step is no free move
    (the direction of each step is chosen to give the fewest turns: with 2 θ-layers +θ and −θ
    reach the same voxel)."""
    if len(path) == 1:
        return (0, 0)
    turns = {}
    for u, w in zip(path, path[1:]):
        options = [d for d in range(6) if (u, d, w) in free_moves]
        if not options:
            return None
        if not turns:
            turns = {d: 0 for d in options}
        else:
            turns = {d: min(t + (d != e) for e, t in turns.items()) for d in options}
    return (min(turns.values()), len(path) - 1)


# --------------------------------------------------------------------------- the maps

HAND_MAPS = {
    # a 2-D maze: detours that save turns, and ties between turns that differ in moves
    "maze_2d": ([
        """
        ........
        .##.###.
        .#....#.
        .#.##.#.
        ...#....
        .###.##.
        ........
        """,
    ], ()),
    # a U: the fewest-turn route may move away from the goal first
    "u_turn": ([
        """
        .......
        .#####.
        .#...#.
        .#.#.#.
        ...#...
        """,
    ], ()),
    # 3 θ-layers, each with its own walls: the θ column is a cycle (k = 2 -> 0 wraps)
    "layers_3": ([
        """
        ......
        .##...
        ...#..
        ##.#.#
        ......
        """,
        """
        ...#..
        .#.#..
        .#....
        .#.##.
        ......
        """,
        """
        ..#...
        ..#.#.
        ......
        #.##..
        ...#..
        """,
    ], ()),
    # 2 θ-layers: +θ and −θ join the same two voxels over different edges; some of each blocked
    "two_layers": ([
        """
        .....
        .#.#.
        .....
        ##.#.
        """,
        """
        ..#..
        .....
        .#.#.
        .....
        """,
    ], [(0, 0, 2, 4), (1, 2, 0, 4), (0, 2, 4, 4), (1, 3, 0, 4), (1, 1, 1, 0), (0, 2, 2, 2)]),
    # 4 θ-layers and edges blocked between free voxels (a sweep that collides), in x, y and θ
    "layers_4_blocked_edges": ([
        """
        .....
        .#...
        ...#.
        .....
        """,
        """
        .....
        ...#.
        .#...
        .....
        """,
        """
        ..#..
        .....
        .....
        ..#..
        """,
        """
        .....
        .....
        .##..
        .....
        """,
    ], [(0, 0, 0, 0), (0, 1, 2, 0), (1, 0, 3, 2), (2, 1, 1, 2), (3, 3, 0, 0), (0, 2, 2, 4), (1, 1, 1, 4),
        (3, 0, 4, 4), (2, 3, 4, 4), (0, 3, 1, 2), (1, 2, 4, 2)]),
}


def generated_maps():
    """A few maps filled from fixed seeds (the same maps every run): 25-35 % blocked voxels and some
    blocked edges between free voxels."""
    out = {}
    for seed, (nt, ny, nx, density) in enumerate([(1, 7, 8, 0.3), (3, 5, 6, 0.25), (4, 4, 5, 0.3), (6, 4, 4, 0.3),
                                                  (2, 5, 6, 0.3), (5, 3, 6, 0.25)]):
        rng = np.random.default_rng(1000 + seed)
        voxels = (rng.random((nt, ny, nx)) < density).astype(np.uint8)
        edges = [(int(k), int(j), int(i), int(d)) for k, j, i, d in
                 zip(rng.integers(0, nt, 8), rng.integers(0, ny, 8), rng.integers(0, nx, 8), rng.choice([0, 2, 4], 8))]
        out[f"seeded_{seed}_{nt}x{ny}x{nx}"] = finish_bits(voxels, edges)
    return out


MAPS = {name: bits_from_layers(layers, edges) for name, (layers, edges) in HAND_MAPS.items()} | generated_maps()


def astar_rr_from_every_start(bits3: np.ndarray, goal: int, starts):
    """``{start: (path, turns, moves)}`` of the A*RR kernel, as the planner calls it (links from the goal)."""
    nt, ny, nx = bits3.shape
    bits = bits3.reshape(-1)
    links = box_links.link_distance(bits, goal, nt, ny, nx)
    n = bits.size
    slot, vslot = lattice.sparse_index("test_rr_states", 6 * n), lattice.sparse_index("test_rr_voxels", n)
    out = {}
    for start in starts:
        path, turns, moves, _, _ = box_astar.astar_turns(bits, start, goal, nt, ny, nx, 0, links, slot, vslot)
        out[start] = ([int(v) for v in path], int(turns), int(moves))
    return out


# --------------------------------------------------------------------------- the tests


def test_the_brute_force_knows_the_hand_computed_optima():
    """The reference search itself, on answers worked out by hand."""
    bits = bits_from_layers(["""
        .....
        .###.
        .....
        """])  # the top row of the drawing is j = 2
    nt, ny, nx = bits.shape
    incoming = {}
    for u, d, w in moves_of(bits):
        incoming.setdefault(w, []).append((u, d))
    # from (i=2, j=0) to (i=2, j=2) round the wall: left 2, up 2, right 2 (or the mirror): 2 turns, 6 moves
    assert optimum_to(2 * nx + 2, incoming)[0 * nx + 2] == (2, 6)
    # from (0, 0) to (4, 0): one straight run of 4
    assert optimum_to(4, incoming)[0] == (0, 4)
    # from (0, 2) to (4, 0): right 4 and down 2, in either order: 1 turn, 6 moves
    assert optimum_to(4, incoming)[2 * nx + 0] == (1, 6)
    # from (1, 0) to (1, 2): 2 turns; round the near end of the wall (left) is 4 moves, round the far end 8
    assert optimum_to(2 * nx + 1, incoming)[1] == (2, 4)
    assert 1 * nx + 1 not in optimum_to(4, incoming)


@pytest.mark.parametrize("name", sorted(MAPS))
def test_astar_rr_returns_the_exact_turns_and_moves_for_every_pair(name):
    bits3 = MAPS[name]
    free_moves = set(moves_of(bits3))
    incoming: dict[int, list[tuple[int, int]]] = {}
    for u, d, w in free_moves:
        incoming.setdefault(w, []).append((u, d))
    free = [int(v) for v in np.flatnonzero((bits3.reshape(-1) & VOXEL) == 0)]
    assert len(free) >= 20
    pairs = 0
    for goal in free:
        optimum = optimum_to(goal, incoming)
        for start, (path, turns, moves) in astar_rr_from_every_start(bits3, goal, free).items():
            expected = (0, 0) if start == goal else optimum.get(start)
            if expected is None:
                assert len(path) == 0 and (turns, moves) == (-1, -1), (name, start, goal)
                continue
            pairs += 1
            got = (turns, moves)
            assert got == expected, f"{name}: start {start} goal {goal}: A*RR {got}, optimum {expected}"
            assert path[0] == start and path[-1] == goal
            assert path_cost(path, free_moves) == got, (name, start, goal, path)
    assert pairs >= 100, pairs  # the map is connected enough to be worth checking


def test_the_planner_reports_the_optimum_through_its_public_entry_point():
    """``get_planner("astar_rr").plan`` on a C-space made of one hand map: the result's metrics are the
    optimum (reconfigurations counted from the path's segments, moves from its length)."""
    bits3 = MAPS["layers_3"]
    nt, ny, nx = bits3.shape
    env = parse_environment({"bounds": [0, 0, nx, ny], "obstacles": [],
                             "robot": {"kind": "polygon", "footprint": [[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]]}})
    grid = Grid(bounds=(0.0, 0.0, float(nx), float(ny)), resolution=1.0, theta_steps=nt)
    space = CSpace(grid=grid, bits=bits3.copy())
    spec = get_planner("astar_rr")
    free_moves = set(moves_of(bits3))
    incoming: dict[int, list[tuple[int, int]]] = {}
    for u, d, w in free_moves:
        incoming.setdefault(w, []).append((u, d))
    free = [int(v) for v in np.flatnonzero((bits3.reshape(-1) & VOXEL) == 0)]
    checked = 0
    for goal in free[::5]:
        optimum = optimum_to(goal, incoming)
        for start in free[::3]:
            if start == goal or start not in optimum:
                continue
            problem = Problem(env=env, space=space, start=grid.configuration_of(space.voxel(start)),
                              goal=grid.configuration_of(space.voxel(goal)))
            result = spec.plan(problem, space, spec.parse_params({}), voxel_query(space, space.voxel(start), space.voxel(goal)))
            assert result.found
            assert (result.metrics.reconfigurations, result.metrics.moves) == optimum[start], (start, goal)
            assert result.metrics.cost == optimum[start][0]
            checked += 1
    assert checked >= 30

