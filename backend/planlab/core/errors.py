"""Errors raised by the planning core.

Every refusal of bad input is an :class:`InvalidInput` that names the field it is
about (``obstacles[3] (id "pillar")``, ``grid.resolution``, ``start``) and the reason,
so that the CLI, the API and the workbench can show it as it is.
"""

from __future__ import annotations


class PlanlabError(Exception):
    """Base class of every error planlab raises on purpose."""


class InvalidInput(PlanlabError, ValueError):
    """Input that planlab refuses; ``field`` names where, ``reason`` says why."""

    def __init__(self, field: str, reason: str):
        self.field = field
        self.reason = reason
        super().__init__(f"{field}: {reason}" if field else reason)

    def to_dict(self) -> dict:
        return {"field": self.field, "message": str(self)}


class TooLarge(InvalidInput):
    """Input over a size limit (vertices, voxels): the API answers 413 for it."""
