"""Limits and defaults shared by the core, the service and the command line (no imports: cheap to load)."""

#: The largest grid (θ-layers × rows × columns) built unless asked otherwise.
DEFAULT_MAX_VOXELS = 50_000_000
