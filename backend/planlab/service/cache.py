"""The C-space cache: content-addressed, bit-packed, compressed files in the data directory.

The key is :func:`planlab.core.cspace.content_key` (geometry, robot, grid, mode), so
an edit that changes nothing the C-space depends on still hits.  A voxel's bits use
four bits (blocked, +x, +y, +θ edges), so two voxels share a byte; the bytes are then
zlib-compressed.  Files are written to a temporary name and renamed, so readers never
see half a file and concurrent writers of the same key are harmless.

A small in-memory LRU keeps the last few C-spaces of this process (workers serve many
jobs on the same map).
"""

from __future__ import annotations

import json
import os
import tempfile
import threading
import zlib
from collections import OrderedDict
from pathlib import Path
from typing import Callable

import numpy as np

from ..core import cspace as cspace_module
from ..core.cspace import CSpace, CSpaceMode
from ..core.environment import Environment
from ..core.grid import Grid

MAGIC = b"PLANLAB-CSPACE-1\n"


def pack(space: CSpace) -> bytes:
    """The file bytes of ``space``: magic, a JSON header line, zlib of the nibble-packed bits."""
    flat = space.bits.reshape(-1).astype(np.uint8)
    if flat.size % 2:
        flat = np.append(flat, np.uint8(0))
    nibbles = (flat[0::2] << 4) | (flat[1::2] & 0x0F)
    header = {"key": space.key, "shape": list(space.bits.shape), "mode": space.mode, "build_ms": space.build_ms}
    return MAGIC + json.dumps(header).encode() + b"\n" + zlib.compress(nibbles.tobytes(), 6)


def unpack(blob: bytes, grid: Grid) -> CSpace:
    if not blob.startswith(MAGIC):
        raise ValueError("not a planlab C-space file")
    header_line, payload = blob[len(MAGIC):].split(b"\n", 1)
    header = json.loads(header_line)
    shape = tuple(header["shape"])
    if shape != grid.shape:
        raise ValueError(f"cached shape {shape} does not match the grid {grid.shape}")
    nibbles = np.frombuffer(zlib.decompress(payload), dtype=np.uint8)
    flat = np.empty(nibbles.size * 2, dtype=np.uint8)
    flat[0::2] = nibbles >> 4
    flat[1::2] = nibbles & 0x0F
    bits = np.ascontiguousarray(flat[: int(np.prod(shape))].reshape(shape))
    return CSpace(grid=grid, bits=bits, mode=header["mode"], key=header["key"], build_ms=float(header["build_ms"]))


class CSpaceCache:
    """``get_or_build`` is a :data:`planlab.pipeline.CSpaceProvider` ("hit" or "miss")."""

    def __init__(self, directory: Path | str | None, memory_items: int = 4):
        self.directory = Path(directory) if directory else None
        self._memory: OrderedDict[str, CSpace] = OrderedDict()
        self._memory_items = memory_items
        self._lock = threading.Lock()

    def path(self, key: str) -> Path | None:
        return self.directory / key[:2] / f"{key}.cspace" if self.directory else None

    def get(self, key: str, grid: Grid) -> CSpace | None:
        with self._lock:
            if key in self._memory:
                self._memory.move_to_end(key)
                return self._memory[key]
        path = self.path(key)
        if path is None or not path.exists():
            return None
        try:
            space = unpack(path.read_bytes(), grid)
        except (OSError, ValueError, zlib.error):
            return None  # a damaged file is a miss; the next build overwrites it
        self._remember(space)
        return space

    def put_blob(self, key: str, blob: bytes) -> None:
        path = self.path(key)
        if path is None or path.exists():
            return
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=".tmp-")
        try:
            with os.fdopen(handle, "wb") as out:
                out.write(blob)
            os.replace(temporary, path)
        except BaseException:
            Path(temporary).unlink(missing_ok=True)
            raise

    def put(self, space: CSpace) -> None:
        self._remember(space)
        self.put_blob(space.key, pack(space))

    def get_or_build(self, env: Environment, grid: Grid, mode: CSpaceMode = "exact",
                     on_build: Callable[[], None] | None = None,
                     progress: Callable[[float, str], None] | None = None) -> tuple[CSpace, str]:
        """The cached C-space, else a fresh build (``on_build`` is called before building,
        ``progress(fraction, message)`` during it)."""
        key = cspace_module.content_key(env, grid, mode)
        space = self.get(key, grid)
        if space is not None:
            return space, "hit"
        if on_build is not None:
            on_build()
        space = cspace_module.build(env, grid, mode, progress=progress)
        self.put(space)
        return space, "miss"

    def _remember(self, space: CSpace) -> None:
        with self._lock:
            self._memory[space.key] = space
            self._memory.move_to_end(space.key)
            while len(self._memory) > self._memory_items:
                self._memory.popitem(last=False)
