"""The compiled wavefront against a plain breadth-first search over the same edges."""

from __future__ import annotations

from collections import deque

import numpy as np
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
    kernels._close_edges(bits, nt, ny, nx)
    return bits.reshape(-1)


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 5), st.integers(1, 7), st.integers(1, 7), st.floats(0, 0.5), st.integers(0, 2**32 - 1))
def test_wavefront_equals_breadth_first_search(nt, ny, nx, density, seed):
    rng = np.random.default_rng(seed)
    bits = random_bits(rng, nt, ny, nx, density)
    goal = int(rng.integers(bits.size))
    ours = kernels.wavefront(bits, goal, nt, ny, nx)
    assert np.array_equal(ours, python_bfs(bits, goal, nt, ny, nx))


def test_theta_wraps_and_unreachable_is_minus_one():
    nt, ny, nx = 8, 1, 2
    bits = np.zeros((nt, ny, nx), dtype=np.uint8)
    bits[:, :, 1] = kernels.VOXEL  # the second column is blocked everywhere
    kernels._close_edges(bits, nt, ny, nx)
    flat = bits.reshape(-1)
    dist = kernels.wavefront(flat, 0, nt, ny, nx)
    layers = dist.reshape(nt, ny, nx)[:, 0, 0]
    assert list(layers) == [0, 1, 2, 3, 4, 3, 2, 1]  # layer 7 is one step from layer 0
    assert np.all(dist.reshape(nt, ny, nx)[:, 0, 1] == -1)
