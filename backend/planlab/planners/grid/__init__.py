"""The grid family: shortest paths of a point or disc robot over a 2-D occupancy grid.

The space is :class:`planlab.core.occupancy.OccupancyGrid` (``build_occupancy`` from
an environment, or ``OccupancyGrid.from_array``); each algorithm is one function over
it, cells in and a :class:`GridPath` out:

* :func:`dijkstra` (and :func:`dijkstra_distances`, a whole distance field);
* :func:`bellman_ford` (queue-based, Bellman-Ford-Moore) and :func:`bellman_ford_csr`
  for any graph, negative weights and negative-cycle detection included;
* :func:`astar`: A* and weighted A* with the octile, Euclidean, Manhattan or zero
  heuristic, and the suboptimality bound it guarantees;
* :class:`DStarLite`: Koenig & Likhachev's incremental replanner (cells that change,
  a start that moves).

The first three come from *A survey of obstacle avoidance algorithms*
(``../shared/papers/obstacle-avoidance-algorithms-survey.txt``), D* Lite from its
AAAI 2002 paper.  :mod:`.planners` registers them (space ``grid2d``).
"""

from ._common import GridPath
from .astar import HEURISTICS, astar, is_admissible, suboptimality_bound
from .bellman_ford import ShortestPaths, bellman_ford, bellman_ford_csr
from .dijkstra import dijkstra, dijkstra_distances
from .dstar_lite import DStarLite
from . import planners  # noqa: F401,E402  (registration)

__all__ = [
    "GridPath", "ShortestPaths", "HEURISTICS", "DStarLite",
    "astar", "bellman_ford", "bellman_ford_csr", "dijkstra", "dijkstra_distances", "is_admissible", "suboptimality_bound",
]
