"""The compiled wavefront against a plain breadth-first search over the same edges."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planlab.core import kernels


def python_bfs(bits, goal, nt, ny, nx):
    dist = np.full(bits.size, -1, dtype=np.int64)
    if bits[goal] & kernels.VOXEL:
        return dist
    dist[goal] = 0
    queue = deque([goal])
    while queue:
        cur = queue.popleft()
        for d in range(6):
            nb = kernels.step(cur, bits, d, nt, ny, nx)
            if nb >= 0 and dist[nb] < 0:
                dist[nb] = dist[cur] + 1
                queue.append(nb)
    return dist


def random_bits(rng, nt, ny, nx, density):
    blocked = rng.random((nt, ny, nx)) < density
    bits = (blocked * kernels.VOXEL).astype(np.uint8)
    extra = rng.random((3, nt, ny, nx)) < density / 2  # edges blocked on their own, as thin obstacles do
    bits |= (extra[0] * kernels.EDGE_X) | (extra[1] * kernels.EDGE_Y) | (extra[2] * kernels.EDGE_T)
    kernels.close_edges(bits)
    return bits.reshape(-1)


def test_theta_wraps_and_unreachable_is_minus_one():
    nt, ny, nx = 8, 1, 2
    bits = np.zeros((nt, ny, nx), dtype=np.uint8)
    bits[:, :, 1] = kernels.VOXEL  # the second column is blocked everywhere
    kernels.close_edges(bits)
    flat = bits.reshape(-1)
    dist = kernels.wavefront(flat, 0, nt, ny, nx)
    layers = dist.reshape(nt, ny, nx)[:, 0, 0]
    assert list(layers) == [0, 1, 2, 3, 4, 3, 2, 1]  # layer 7 is one step from layer 0
    assert np.all(dist.reshape(nt, ny, nx)[:, 0, 1] == -1)


def python_link_distance(bits, goal, nt, ny, nx):
    """Plain BFS over straight runs: distance L+1 = reachable along one free ray from distance L."""
    links = np.full(bits.size, -1, dtype=np.int64)
    if bits[goal] & kernels.VOXEL:
        return links
    links[goal] = 0
    frontier, level = [goal], 0
    while frontier:
        nxt = []
        for u in frontier:
            for d in range(6):
                w = kernels.step(u, bits, d, nt, ny, nx)
                steps = 0
                while w >= 0 and steps <= bits.size:
                    if links[w] < 0:
                        links[w] = level + 1
                        nxt.append(w)
                    w = kernels.step(w, bits, d, nt, ny, nx)
                    steps += 1
        frontier, level = nxt, level + 1
    return links


@pytest.mark.parametrize("kernel, reference", [
    (kernels.wavefront, python_bfs),
    (kernels.link_distance, python_link_distance),
], ids=["wavefront", "link_distance"])
@settings(max_examples=60, deadline=None)
@given(st.integers(1, 5), st.integers(1, 7), st.integers(1, 7), st.floats(0, 0.5), st.integers(0, 2**32 - 1))
def test_compiled_searches_equal_plain_python_searches(kernel, reference, nt, ny, nx, density, seed):
    rng = np.random.default_rng(seed)
    bits = random_bits(rng, nt, ny, nx, density)
    goal = int(rng.integers(bits.size))
    assert np.array_equal(kernel(bits, goal, nt, ny, nx), reference(bits, goal, nt, ny, nx))
