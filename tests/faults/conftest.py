"""Fixtures of the fault-injection tests: API servers of their own (tests/api/apitools.py's Server)."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1] / "api"))  # for ``apitools``, whatever the import mode

from apitools import make_server  # noqa: E402,F401  (a fixture, shared with tests/api)
