"""One tab's animations (the path's box, the θ-layer sweep, the search replay) on one thread.

A *track* is a step function called every ``period`` seconds, the first time at once, until
it returns False, is replaced by a track of the same name, or is stopped. The steps run one
after another on the player's thread, never two at once.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time
from collections.abc import Callable

log = logging.getLogger(__name__)

#: ``step() -> False`` ends the track; any other answer (None included) keeps it playing.
Step = Callable[[], bool | None]


@dataclasses.dataclass(eq=False)
class _Track:
    step: Step
    period: float
    due: float


class Player:
    """Plays named tracks on one daemon thread (started with the player, ended by :meth:`close`)."""

    def __init__(self, name: str = "planlab-player"):
        self._tracks: dict[str, _Track] = {}
        self._changed = threading.Condition()
        self._closed = False
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def play(self, name: str, step: Step, period: float) -> None:
        """Call ``step`` now and then every ``period`` seconds (replacing the track of that name)."""
        with self._changed:
            if self._closed:
                return
            self._tracks[name] = _Track(step, period, time.monotonic())
            self._changed.notify()

    def stop(self, *names: str) -> None:
        """Stop the named tracks (every track when none is named); a step already running finishes."""
        with self._changed:
            for name in names or list(self._tracks):
                self._tracks.pop(name, None)

    def playing(self, name: str) -> bool:
        with self._changed:
            return name in self._tracks

    def close(self) -> None:
        with self._changed:
            self._closed = True
            self._tracks.clear()
            self._changed.notify()

    def _due(self) -> list[tuple[str, _Track]] | None:
        """Wait for the tracks whose time has come (None once the player is closed)."""
        with self._changed:
            while not self._closed:
                now = time.monotonic()
                due = [(name, track) for name, track in self._tracks.items() if track.due <= now]
                if due:
                    return due
                wake = min((track.due for track in self._tracks.values()), default=None)
                self._changed.wait(None if wake is None else wake - now)
            return None

    def _run(self) -> None:
        while (due := self._due()) is not None:
            for name, track in due:
                try:
                    more = track.step() is not False
                except Exception:  # a drawing bug ends its track, not the player
                    log.exception("animation %s failed", name)
                    more = False
                with self._changed:
                    if self._tracks.get(name) is not track:
                        continue  # stopped or replaced meanwhile
                    if more:
                        track.due = time.monotonic() + track.period
                    else:
                        del self._tracks[name]
