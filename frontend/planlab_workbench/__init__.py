"""planlab's browser workbench (viser): draw environments, inspect C-space θ-layers, compare planners.

It holds no planning logic: everything it shows comes from the REST API through
:class:`planlab.client.Client`.

It serves a page against a running API (a blocking call)::

    import planlab_workbench
    planlab_workbench.run("http://127.0.0.1:8000", port=8080)
"""

from ._app import Workbench
from ._cli import build_parser, cli_main, run

__all__ = ["Workbench", "run", "cli_main", "build_parser"]
