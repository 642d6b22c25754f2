"""The discretisation of (x, y, θ): cell centres, θ-layers and the six moves.

Cell ``(i, j)`` has its centre at ``bounds_min + (i + 0.5) * resolution``; layer ``k``
is the orientation ``k * 360 / theta_steps`` degrees.  The cells cover the bounds: when
a side is not a whole number of cells, the last cell sticks out past the bounds, and
its part outside is blocked like the bounds themselves (the C-space build tests the
robot against the bounds, wherever a centre lies).  Voxels are indexed
``[k, j, i]`` (θ, y, x) and, in the compiled kernels, by the flat index
``(k * ny + j) * nx + i``.

The six moves of the 6-neighbourhood are numbered as in :data:`DIRECTIONS`; θ wraps.

>>> grid = Grid(bounds=(0, 0, 10, 5), resolution=1.0, theta_steps=4)
>>> grid.shape
(4, 5, 10)
>>> grid.voxel_of((2.4, 0.6, 95))
(1, 0, 2)
>>> grid.configuration_of((1, 0, 2))
(2.5, 0.5, 90.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .environment import Environment, PointRobot
from .limits import DEFAULT_MAX_VOXELS
from .errors import InvalidInput, TooLarge

#: Move names, indexed as the kernels number them.
DIRECTIONS = ("+x", "-x", "+y", "-y", "+theta", "-theta")
DIRECTION_INDEX = {name: index for index, name in enumerate(DIRECTIONS)}
#: Default θ layers (5°).
DEFAULT_THETA_STEPS = 72
#: Default number of cells along the longer side when neither file nor caller gives a resolution.
DEFAULT_CELLS_LONG_SIDE = 200


@dataclass(frozen=True)
class Grid:
    """Bounds, resolution (world units per cell) and θ-layers over 360°."""

    bounds: tuple[float, float, float, float]
    resolution: float
    theta_steps: int

    @property
    def nx(self) -> int:
        return _cells(self.bounds[2] - self.bounds[0], self.resolution)

    @property
    def ny(self) -> int:
        return _cells(self.bounds[3] - self.bounds[1], self.resolution)

    @property
    def nt(self) -> int:
        return self.theta_steps

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(theta_steps, ny, nx)``: the C-space array's shape."""
        return (self.nt, self.ny, self.nx)

    @property
    def voxels(self) -> int:
        return self.nt * self.ny * self.nx

    @property
    def theta_step_deg(self) -> float:
        return 360.0 / self.theta_steps

    def x_of(self, i: int) -> float:
        return self.bounds[0] + (i + 0.5) * self.resolution

    def y_of(self, j: int) -> float:
        return self.bounds[1] + (j + 0.5) * self.resolution

    def theta_of(self, k: int) -> float:
        return (k % self.theta_steps) * self.theta_step_deg

    def configuration_of(self, voxel: tuple[int, int, int]) -> tuple[float, float, float]:
        k, j, i = voxel
        return (self.x_of(i), self.y_of(j), self.theta_of(k))

    def voxel_of(self, configuration) -> tuple[int, int, int]:
        """The voxel whose centre is nearest to ``(x, y, theta_deg)`` (clamped to the grid)."""
        x, y, theta = configuration
        i = min(max(int(math.floor((x - self.bounds[0]) / self.resolution)), 0), self.nx - 1)
        j = min(max(int(math.floor((y - self.bounds[1]) / self.resolution)), 0), self.ny - 1)
        k = int(round((theta % 360.0) / self.theta_step_deg)) % self.theta_steps
        return (k, j, i)

    def to_json(self) -> dict:
        return {"resolution": self.resolution, "theta_steps": self.theta_steps, "shape": list(self.shape)}


def _cells(length: float, resolution: float) -> int:
    """Cells needed to cover ``length`` (a last partial cell counts; 1e-9 absorbs rounding)."""
    return max(1, int(math.ceil(length / resolution - 1e-9)))


def make_grid(
    env: Environment,
    resolution: float | None = None,
    theta_steps: int | None = None,
    *,
    max_voxels: int = DEFAULT_MAX_VOXELS,
) -> Grid:
    """The grid for ``env``: explicit values, else the file's ``grid``, else defaults.

    A point robot has a single θ-layer whatever is asked (its orientation does not
    matter).  Raises :class:`InvalidInput` (field ``grid``) for a non-positive
    resolution or a grid over ``max_voxels``, giving the size it would have.
    """
    spec = env.grid
    if resolution is None:
        resolution = spec.resolution if spec else max(env.bounds[2] - env.bounds[0], env.bounds[3] - env.bounds[1]) / DEFAULT_CELLS_LONG_SIDE
    if theta_steps is None:
        theta_steps = spec.theta_steps if spec else DEFAULT_THETA_STEPS
    if not (isinstance(resolution, (int, float)) and math.isfinite(resolution) and resolution > 0):
        raise InvalidInput("grid.resolution", f"must be a positive finite number, got {resolution!r}")
    if not (isinstance(theta_steps, int) and 1 <= theta_steps <= 3600):
        raise InvalidInput("grid.theta_steps", f"must be an integer from 1 to 3600, got {theta_steps!r}")
    if isinstance(env.robot, PointRobot):
        theta_steps = 1
    grid = Grid(bounds=tuple(float(b) for b in env.bounds), resolution=float(resolution), theta_steps=theta_steps)
    width, height = env.bounds[2] - env.bounds[0], env.bounds[3] - env.bounds[1]
    if (width / resolution) * (height / resolution) * theta_steps > max_voxels:  # before counting cells of a huge grid
        raise TooLarge(
            "grid",
            f"{theta_steps} x {_cells(height, resolution):,} x {_cells(width, resolution):,} = {grid.voxels:,} voxels "
            f"is over the limit of {max_voxels:,}; use a coarser resolution or fewer theta_steps",
        )
    return grid
