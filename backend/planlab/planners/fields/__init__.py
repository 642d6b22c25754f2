"""Potential-field planners for point and disc robots, in continuous space.

From *Path Planning in Static and Dynamic Environments*, section 12.9:

* :func:`apf` (:mod:`.apf`): steepest descent on the attractive + repulsive potentials
  (eqs. 12.6-12.13), collision-checked steps, local minima reported;
* :func:`apf_pso` (:mod:`.apf_pso`): the factors (k_a, K_rep) tuned by PSO, the chapter's
  ten steps (eqs. 12.20-12.23);
* :func:`potential_field` (:mod:`.apf`): the potential sampled on a grid, for a heat map.

Each function takes raw polygons, bounds, start, goal and the robot's radius; the modules
state the readings chosen.  :mod:`.planners` registers ``apf`` and ``apf_pso`` (space ``continuous``).
"""

from .apf import ApfResult, FieldFactors, PotentialGrid, apf, potential_field
from .apf_pso import ApfPsoResult, apf_pso
from . import planners  # noqa: F401,E402  (registration of apf, apf_pso)

__all__ = ["ApfPsoResult", "ApfResult", "FieldFactors", "PotentialGrid", "apf", "apf_pso", "potential_field"]
