"""Following an API job to its end: its event stream, with polling when the stream breaks.

One :class:`JobFollower` per tab serves every job the tab starts (a plan, a C-space build,
a benchmark): each update goes to the job's progress bar and status line, and is recorded in
:attr:`JobFollower.updates` (the tests read what the tab showed).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

from planlab.client import TERMINAL_STATUSES, ApiError, Client

from ._api import is_unreachable

log = logging.getLogger(__name__)

#: How long a job is polled for once its event stream broke, and how often (and how often while the API is gone).
POLL_FOR_S = 600.0
POLL_EVERY_S = 0.2
POLL_DOWN_EVERY_S = 0.5


class JobFollower:
    """Follows one tab's jobs; ``closed()`` ends a poll when the tab has closed, ``notify`` says why a job failed."""

    def __init__(self, api: Client, closed: Callable[[], bool], notify: Callable[..., object]):
        self.api = api
        self.closed = closed
        self.notify = notify
        #: What the tab showed of each job it followed: ``{job id: [{"status", "progress", "message"}, ...]}``.
        self.updates: dict[str, list[dict]] = {}

    def follow(self, job_id: str, bar, status) -> dict:
        """Follow a job by its event stream (polling when the stream breaks) until it ends; its last state."""
        job: dict = {"status": "queued"}
        try:
            for job in self.api.events(job_id):
                self.show(job, bar, status)
                if job["status"] in TERMINAL_STATUSES:
                    return job
        except ApiError as error:
            if not is_unreachable(error) and error.status != 404:
                raise
        except Exception:  # the stream broke mid-way (API restart); polling below picks it up
            log.info("event stream of job %s broke; polling", job_id)
        return self._poll(job_id, job, bar, status)

    def _poll(self, job_id: str, job: dict, bar, status) -> dict:
        deadline = time.monotonic() + POLL_FOR_S
        while time.monotonic() < deadline and not self.closed():
            try:
                job = self.api.job(job_id)
            except ApiError as error:
                if not is_unreachable(error):
                    raise
                time.sleep(POLL_DOWN_EVERY_S)
                continue
            self.show(job, bar, status)
            if job["status"] in TERMINAL_STATUSES:
                return job
            time.sleep(POLL_EVERY_S)
        return job

    def show(self, job: dict, bar, status) -> None:
        progress = float(job.get("progress") or 0.0)
        self.updates.setdefault(job["id"], []).append(
            {"status": job["status"], "progress": progress, "message": job.get("message")})
        bar.value = max(0.0, min(100.0, 100.0 * progress))
        status.content = f"Job `{job['id']}`: {job['status']} {100 * progress:.0f}% {job.get('message') or ''}"

    def succeeded(self, job: dict, status, what: str) -> bool:
        """True for a succeeded job; otherwise say how it ended (a failure with the API's reason, also as a notification)."""
        if job["status"] == "succeeded":
            return True
        if job["status"] == "cancelled":
            status.content = f"{what} (job `{job['id']}`) was cancelled."
            return False
        error = job.get("error") or {}
        message = error.get("message") or job.get("message") or "no reason given"
        status.content = f"{what} (job `{job['id']}`) **{job['status']}**: {message}"
        self.notify(f"{what} failed", message, color="red", seconds=20.0)
        return False
