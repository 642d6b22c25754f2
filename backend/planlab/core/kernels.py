"""Temporary: the old home of every kernel, re-exported while the tests move to the new modules.

The kernels now live beside their owners: :mod:`planlab.core.lattice` (bits, moves,
sparse sets), :mod:`planlab.core.cspace_kernels` (polygon kernels, the C-space build),
:mod:`planlab.core.search` (BFS distance field, heap, A*), and each planner family's
package under :mod:`planlab.planners`.  This module goes once nothing imports it.
"""

from .cspace_kernels import *  # noqa: F401,F403
from .cspace_kernels import BOUNDS_SLACK, close_edges, minkowski_merge, minkowski_sum, raster_convex  # noqa: F401
from .lattice import *  # noqa: F401,F403
from .lattice import (EDGE_T, EDGE_X, EDGE_Y, UNREACHED, VOXEL, directions_of, edges_free, neighbours,  # noqa: F401
                      sparse_index, step)
from .lattice import unsafe_step as _unsafe_step  # noqa: F401
from .search import astar_distance, wavefront  # noqa: F401
from ..planners.box_pushing.astar import astar_turns, link_distance, link_distance_rays  # noqa: F401,E402
from ..planners.box_pushing.route_graph import expand_runs, route_graph  # noqa: F401,E402
from ..planners.box_pushing.wavefront_descent import descend, reach, reach_descent  # noqa: F401,E402
from .search import heap_pop as _heap_pop, heap_push as _heap_push  # noqa: F401,E402
from .lattice import sparse_member as _member, enlarged as _grown, wrapped_distance as _wrap  # noqa: F401,E402
