"""The compiled wavefront against a plain breadth-first search over the same edges."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planlab.planners.box_pushing import links as box_links
from planlab.core import cspace_kernels
from planlab.core import lattice
from planlab.core import search


def python_bfs(bits, goal, nt, ny, nx):
    dist = np.full(bits.size, -1, dtype=np.int64)
    if bits[goal] & lattice.VOXEL:
        return dist
    dist[goal] = 0
    queue = deque([goal])
    while queue:
        cur = queue.popleft()
        for d in range(6):
            nb = lattice.step(cur, bits, d, nt, ny, nx)
            if nb >= 0 and dist[nb] < 0:
                dist[nb] = dist[cur] + 1
                queue.append(nb)
    return dist


def random_bits(rng, nt, ny, nx, density):
    blocked = rng.random((nt, ny, nx)) < density
    bits = (blocked * lattice.VOXEL).astype(np.uint8)
    extra = rng.random((3, nt, ny, nx)) < density / 2  # edges blocked on their own, as thin obstacles do
    bits |= (extra[0] * lattice.EDGE_X) | (extra[1] * lattice.EDGE_Y) | (extra[2] * lattice.EDGE_T)
    cspace_kernels.close_edges(bits)
    return bits.reshape(-1)


def test_theta_wraps_and_unreachable_is_minus_one():
    nt, ny, nx = 8, 1, 2
    bits = np.zeros((nt, ny, nx), dtype=np.uint8)
    bits[:, :, 1] = lattice.VOXEL  # the second column is blocked everywhere
    cspace_kernels.close_edges(bits)
    flat = bits.reshape(-1)
    dist = search.wavefront(flat, 0, nt, ny, nx)
    layers = dist.reshape(nt, ny, nx)[:, 0, 0]
    assert list(layers) == [0, 1, 2, 3, 4, 3, 2, 1]  # layer 7 is one step from layer 0
    assert np.all(dist.reshape(nt, ny, nx)[:, 0, 1] == -1)


def python_link_distance(bits, goal, nt, ny, nx):
    """Plain BFS over straight runs: distance L+1 = reachable along one free ray from distance L."""
    links = np.full(bits.size, -1, dtype=np.int64)
    if bits[goal] & lattice.VOXEL:
        return links
    links[goal] = 0
    frontier, level = [goal], 0
    while frontier:
        nxt = []
        for u in frontier:
            for d in range(6):
                w = lattice.step(u, bits, d, nt, ny, nx)
                steps = 0
                while w >= 0 and steps <= bits.size:
                    if links[w] < 0:
                        links[w] = level + 1
                        nxt.append(w)
                    w = lattice.step(w, bits, d, nt, ny, nx)
                    steps += 1
        frontier, level = nxt, level + 1
    return links


@pytest.mark.parametrize("kernel, reference", [
    (search.wavefront, python_bfs),
    (box_links.link_distance, python_link_distance),
    (box_links.link_distance_rays, python_link_distance),
], ids=["wavefront", "link_distance", "link_distance_rays"])
@settings(max_examples=60, deadline=None)
@given(st.integers(1, 5), st.integers(1, 7), st.integers(1, 7), st.floats(0, 0.5), st.integers(0, 2**32 - 1))
def test_compiled_searches_equal_plain_python_searches(kernel, reference, nt, ny, nx, density, seed):
    rng = np.random.default_rng(seed)
    bits = random_bits(rng, nt, ny, nx, density)
    goal = int(rng.integers(bits.size))
    assert np.array_equal(kernel(bits, goal, nt, ny, nx), reference(bits, goal, nt, ny, nx))


# ----------------------------------------------------------------- run search vs ray search


def raw_bits(rng, nt, ny, nx, density, theta_modes):
    """Random bits *not* closed: edges may be free into blocked voxels, EDGE_T free with nt = 1.

    Only the border holds what the kernels assume (EDGE_X on the last column, EDGE_Y on
    the last row).  Each θ column is random, or (``theta_modes``) made a full free cycle
    or given exactly one blocked θ edge at a random layer, so that its run wraps.
    """
    bits = np.zeros((nt, ny, nx), dtype=np.uint8)
    for bit in (lattice.VOXEL, lattice.EDGE_X, lattice.EDGE_Y, lattice.EDGE_T):
        bits |= ((rng.random((nt, ny, nx)) < density) * bit).astype(np.uint8)
    if theta_modes:
        mode = rng.integers(0, 3, size=(ny, nx))  # 0: random, 1: full cycle, 2: one blocked edge
        cut = rng.integers(0, nt, size=(ny, nx))
        for j in range(ny):
            for i in range(nx):
                if mode[j, i]:
                    bits[:, j, i] &= ~lattice.EDGE_T
                if mode[j, i] == 2:
                    bits[cut[j, i], j, i] |= lattice.EDGE_T
    bits[:, :, nx - 1] |= lattice.EDGE_X
    bits[:, ny - 1, :] |= lattice.EDGE_Y
    return bits.reshape(-1)


@settings(max_examples=300, deadline=None)
@given(nt=st.sampled_from([1, 1, 2, 3, 5, 8]), ny=st.integers(1, 6), nx=st.integers(1, 6),
       density=st.floats(0, 0.6), theta_modes=st.booleans(), closed=st.booleans(),
       blocked_goal=st.booleans(), seed=st.integers(0, 2**32 - 1))
def test_run_search_equals_ray_search(nt, ny, nx, density, theta_modes, closed, blocked_goal, seed):
    """The run search (``link_distance``) gives the ray search's output exactly, dtype and all."""
    rng = np.random.default_rng(seed)
    bits = raw_bits(rng, nt, ny, nx, density, theta_modes)
    if closed:
        shaped = bits.reshape(nt, ny, nx)
        cspace_kernels.close_edges(shaped)
    goal = int(rng.integers(bits.size))
    if blocked_goal:
        bits[goal] |= lattice.VOXEL
    else:
        bits[goal] &= ~lattice.VOXEL  # its edges stay as drawn (closed or not)
    new = box_links.link_distance(bits, goal, nt, ny, nx)
    old = box_links.link_distance_rays(bits, goal, nt, ny, nx)
    assert new.dtype == np.int32 and new.shape == (bits.size,)
    assert np.array_equal(new, old)
    if blocked_goal:
        assert np.all(new == -1)
    else:
        assert new[goal] == 0


def test_full_theta_cycle_is_one_run_and_a_cut_cycle_wraps():
    nt, ny, nx = 6, 1, 1
    bits = np.zeros(nt, dtype=np.uint8)
    bits[:] |= lattice.EDGE_X | lattice.EDGE_Y  # a single cell: θ moves only
    assert list(box_links.link_distance(bits, 2, nt, ny, nx)) == [1, 1, 0, 1, 1, 1]
    bits[3] |= lattice.EDGE_T  # 3 -> 4 blocked: the run is 4, 5, 0, 1, 2, 3 going up
    assert list(box_links.link_distance(bits, 2, nt, ny, nx)) == [1, 1, 0, 1, 1, 1]
    bits[0] |= lattice.EDGE_T  # and 0 -> 1: runs {4, 5, 0} and {1, 2, 3}, no way between
    assert list(box_links.link_distance(bits, 2, nt, ny, nx)) == [-1, 1, 0, 1, -1, -1]
    assert list(box_links.link_distance(bits, 5, nt, ny, nx)) == [1, -1, -1, -1, 1, 0]


def test_links_count_turns_on_an_l_shaped_corridor():
    # 1 layer, 4 x 4: free along the bottom row and the right column only
    nt, ny, nx = 1, 4, 4
    bits = np.full((nt, ny, nx), lattice.VOXEL, dtype=np.uint8)
    bits[0, 0, :] = 0
    bits[0, :, 3] = 0
    cspace_kernels.close_edges(bits)
    links = box_links.link_distance(bits.reshape(-1), 0, nt, ny, nx).reshape(ny, nx)
    assert list(links[0]) == [0, 1, 1, 1]
    assert list(links[1:, 3]) == [2, 2, 2]
    assert np.all(links[1:, :3] == -1)
