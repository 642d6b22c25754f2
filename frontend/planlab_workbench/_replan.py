"""Live re-planning while a handle is dragged: debounced requests, stale answers dropped.

Every request gets the next number of one monotonically increasing sequence. The checked
planners are split into *lanes*, one per planner family (a family shares its per-query
preparation, e.g. the goal's wavefront; different families are independent work that the
API's pool runs side by side). Each lane has at most one request in flight and keeps
only the latest one pending: a drag that moves faster than the API answers never builds
a backlog, and the newest pose is always the next one planned.

An answer is drawn only for the planners whose newest shown answer is older than it
(:meth:`Replanner.offer`, also used by the *Plan* button), so a slow answer never
replaces a newer one on screen. Nothing here plans: ``plan`` is a call of the API.
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor

from planlab.client import ApiError

log = logging.getLogger(__name__)

@dataclasses.dataclass(frozen=True)
class Request:
    seq: int
    planners: tuple[str, ...]
    body: dict


@dataclasses.dataclass(frozen=True)
class Answer:
    """What the API answered to one request: the job and its result, or the error (e.g. a 422)."""

    request: Request
    job: dict | None = None
    result: dict | None = None
    wall_ms: float = 0.0
    error: ApiError | None = None


#: ``plan(planners, body) -> (job, result or None)``: one blocking call of the API.
PlanCall = Callable[[Sequence[str], dict], tuple[dict, dict | None]]


def lanes(planners: Sequence[str], families: dict[str, str]) -> list[tuple[str, ...]]:
    """The checked planners grouped by family, in the order they are given."""
    grouped: dict[str, list[str]] = {}
    for planner in planners:
        grouped.setdefault(families.get(planner, planner), []).append(planner)
    return [tuple(group) for group in grouped.values()]


class Replanner:
    """Per lane one request in flight plus the latest pending; answers go to ``deliver`` only when fresh.

    ``deliver(answer, fresh)`` is called with the planners of the answer that nothing newer has
    been shown for, under the replanner's delivery lock (so two answers never draw at once).
    """

    def __init__(self, plan: PlanCall, deliver: Callable[[Answer, tuple[str, ...]], None], *, threads: int = 4,
                 name: str = "planlab-replan"):
        self._plan = plan
        self._deliver = deliver
        self._seq = itertools.count(1)
        self._lock = threading.Lock()
        self._deliver_lock = threading.Lock()
        self._idle = threading.Condition(self._lock)
        self._busy: set[tuple[str, ...]] = set()
        self._pending: dict[tuple[str, ...], Request] = {}
        self._newest: dict[str, int] = {}
        self._pool = ThreadPoolExecutor(threads, thread_name_prefix=name)
        #: Sequence numbers in the order their requests were sent to the API, and of the answers drawn.
        self.sent: list[int] = []
        self.drawn: list[int] = []
        #: Requests replaced while pending (never sent) and answers dropped as stale.
        self.superseded = 0
        self.stale = 0
        self.last: Request | None = None

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)

    def next_seq(self) -> int:
        return next(self._seq)

    def request(self, groups: Sequence[Sequence[str]], body: dict) -> int:
        """Plan ``body`` for each lane in ``groups`` as soon as the lane is free; the request's number."""
        seq = self.next_seq()
        for group in groups:
            self._enqueue(Request(seq, tuple(group), body))
        with self._lock:
            self.last = Request(seq, tuple(p for group in groups for p in group), body)
        return seq

    def offer(self, seq: int, planners: Sequence[str], draw: Callable[[tuple[str, ...]], None]) -> tuple[str, ...]:
        """Call ``draw(fresh)`` with the planners whose newest shown answer is older than ``seq``."""
        with self._deliver_lock:
            fresh = tuple(p for p in planners if self._newest.get(p, 0) < seq)
            if fresh:
                for planner in fresh:
                    self._newest[planner] = seq
                draw(fresh)
            return fresh

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Block until no lane has a request in flight or pending (benchmarks and tests)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        with self._idle:
            while self._busy:
                remaining = None if deadline is None else deadline - time.monotonic()
                if remaining is not None and remaining <= 0:
                    return False
                self._idle.wait(remaining)
            return True

    # -- lanes ------------------------------------------------------------------

    def _enqueue(self, request: Request) -> None:
        lane = request.planners
        with self._lock:
            if lane in self._busy:
                if lane in self._pending:
                    self.superseded += 1
                self._pending[lane] = request
                return
            self._busy.add(lane)
        self._pool.submit(self._run_lane, request)

    def _run_lane(self, request: Request | None) -> None:
        lane = request.planners
        try:
            while request is not None:
                try:
                    self._answer(self._call(request))
                except Exception:  # a drawing bug must not stop the lane
                    log.exception("live re-planning: drawing the answer to request %d failed", request.seq)
                with self._lock:
                    request = self._pending.pop(lane, None)
        finally:
            with self._idle:
                self._busy.discard(lane)
                self._pending.pop(lane, None)
                self._idle.notify_all()

    def _call(self, request: Request) -> Answer:
        with self._lock:
            self.sent.append(request.seq)
        started = time.perf_counter()
        try:
            job, result = self._plan(request.planners, request.body)
        except ApiError as error:
            return Answer(request, error=error, wall_ms=1000 * (time.perf_counter() - started))
        return Answer(request, job=job, result=result, wall_ms=1000 * (time.perf_counter() - started))

    def _answer(self, answer: Answer) -> None:
        fresh = self.offer(answer.request.seq, answer.request.planners, lambda fresh: self._deliver(answer, fresh))
        with self._lock:
            if fresh:
                self.drawn.append(answer.request.seq)
            else:
                self.stale += 1
