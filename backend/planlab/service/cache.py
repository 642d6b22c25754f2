"""The C-space cache: content-addressed, bit-packed, compressed files in the data directory.

The key is :func:`planlab.core.cspace.content_key` (geometry, robot, grid, mode), so
an edit that changes nothing the C-space depends on still hits.  A voxel's bits use
four bits (blocked, +x, +y, +θ edges), so two voxels share a byte; the bytes are then
zlib-compressed.  Files are written to a temporary name and renamed, so readers never
see half a file and concurrent writers of the same key are harmless.  A write that
fails (disk full, a quota, ``RLIMIT_FSIZE``) is logged and skipped: the C-space serves
the job from memory and the next one builds it again.

A small in-memory LRU keeps the last few C-spaces of this process (workers serve many
jobs on the same map).

The files have a byte budget (``PLANLAB_CACHE_MAX_BYTES``): a file's modification time
is its last use (a hit touches it), and a write that takes the directory over the
budget deletes the least recently used files, never the one just written.  Every
process writing to the directory (the API, local workers, Dask workers on a shared
volume) keeps the budget: the API records it in the directory (``BUDGET_FILE``); a
write and :meth:`CSpaceCache.stats` list the directory, so the files that others wrote
count too (a scan costs about 2 µs a file: 15 ms for the 7,000 files of 2 GiB of
300 KB C-spaces, next to the build that a write follows); evictions are counted in the
directory (``EVICTIONS_FILE``, under an exclusive lock), whoever made them.
"""

from __future__ import annotations

import fcntl
import json
import logging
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

log = logging.getLogger("planlab.service")
MAGIC = b"PLANLAB-CSPACE-1\n"
SUFFIX = ".cspace"
#: The budget in bytes of a cache directory, written there by its owner (the API's service).
BUDGET_FILE = "max_bytes"
#: How many files were deleted to keep the budget, by any process, since the directory was made.
EVICTIONS_FILE = "evictions"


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
    """``get_or_build`` is a :data:`planlab.pipeline.CSpaceProvider` ("hit" or "miss").

    ``max_bytes``: the budget of the directory's files, recorded in the directory for
    the other processes that write to it; None: the budget recorded there, if any.
    """

    def __init__(self, directory: Path | str | None, memory_items: int = 4, max_bytes: int | None = None):
        self.directory = Path(directory) if directory else None
        self._memory: OrderedDict[str, CSpace] = OrderedDict()
        self._memory_items = memory_items
        self._lock = threading.Lock()
        self._max_bytes = max_bytes
        if self.directory is not None and max_bytes is not None:
            self.directory.mkdir(parents=True, exist_ok=True)
            _write_atomically(self.directory / BUDGET_FILE, str(max_bytes).encode())

    def path(self, key: str) -> Path | None:
        return self.directory / key[:2] / f"{key}{SUFFIX}" if self.directory else None

    @property
    def max_bytes(self) -> int | None:
        if self._max_bytes is not None or self.directory is None:
            return self._max_bytes
        try:  # the owner of the budget may have changed it since this process started
            return int((self.directory / BUDGET_FILE).read_text())
        except (OSError, ValueError):
            return None

    def get(self, key: str, grid: Grid) -> CSpace | None:
        with self._lock:
            space = self._memory.get(key)
            if space is not None:
                self._memory.move_to_end(key)
        if space is None:
            space = self._load(key, grid)
            if space is None:
                return None
            self._remember(space)
        self._touch(key)
        return space

    def put_blob(self, key: str, blob: bytes) -> None:
        path = self.path(key)
        if path is None or path.exists():
            return
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            _write_atomically(path, blob)
        except OSError as error:  # disk full, a quota, RLIMIT_FSIZE: the job goes on, uncached
            log.warning("C-space %s not cached: %s", key, error)
            return
        budget = self.max_bytes
        if budget is not None:
            self._evict_beyond(budget, keep=key)

    def put(self, space: CSpace) -> None:
        self._remember(space)
        self.put_blob(space.key, pack(space))

    def stats(self) -> dict:
        """``items`` and ``bytes`` of the files, ``max_bytes`` (None: no budget), ``evictions`` (by any process)."""
        files = self._files()
        return {"items": len(files), "bytes": sum(size for _, size in files.values()), "max_bytes": self.max_bytes,
                "evictions": self._evictions()}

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

    def _load(self, key: str, grid: Grid) -> CSpace | None:
        path = self.path(key)
        if path is None:
            return None
        try:
            blob = path.read_bytes()
        except OSError:
            return None  # not cached, or evicted meanwhile
        try:
            return unpack(blob, grid)
        except (ValueError, zlib.error):
            path.unlink(missing_ok=True)  # a damaged file is a miss; the next build writes it again
            return None

    def _touch(self, key: str) -> None:
        """Mark the file of ``key`` as just used: its modification time is its last use."""
        path = self.path(key)
        if path is not None:
            try:
                os.utime(path)
            except OSError:
                pass  # evicted by another process: the copy in memory still serves

    def _files(self) -> dict[str, tuple[float, int]]:
        """``key -> (last use, size)`` of the directory's files, as listed now."""
        files: dict[str, tuple[float, int]] = {}
        if self.directory is None:
            return files
        try:
            shards = [shard.path for shard in os.scandir(self.directory) if shard.is_dir()]
        except OSError:
            return files
        for shard in shards:
            try:
                entries = list(os.scandir(shard))
            except OSError:
                continue
            for entry in entries:
                if entry.name.endswith(SUFFIX) and not entry.name.startswith("."):
                    try:
                        status = entry.stat()
                    except OSError:
                        continue  # evicted by another process during the listing
                    files[entry.name[: -len(SUFFIX)]] = (status.st_mtime, status.st_size)
        return files

    def _evict_beyond(self, budget: int, keep: str) -> None:
        """Delete the least recently used files until the directory fits ``budget`` (``keep`` stays)."""
        files = self._files()
        total = sum(size for _, size in files.values())
        evicted = 0
        for key, (_, size) in sorted(files.items(), key=lambda item: item[1][0]):
            if total <= budget:
                break
            if key == keep:
                continue
            self.path(key).unlink(missing_ok=True)
            with self._lock:
                self._memory.pop(key, None)
            total -= size
            evicted += 1
        if evicted:
            self._count_evictions(evicted)

    def _count_evictions(self, count: int) -> None:
        with open(self.directory / EVICTIONS_FILE, "a+") as counter:
            fcntl.flock(counter, fcntl.LOCK_EX)  # other processes evict too
            counter.seek(0)
            before = int(counter.read() or 0)
            counter.seek(0)
            counter.truncate()
            counter.write(str(before + count))

    def _evictions(self) -> int:
        try:
            return int((self.directory / EVICTIONS_FILE).read_text() or 0) if self.directory else 0
        except (OSError, ValueError):
            return 0


def _write_atomically(path: Path, data: bytes) -> None:
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=".tmp-")
    try:
        with os.fdopen(handle, "wb") as out:
            out.write(data)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
