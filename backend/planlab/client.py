"""A small typed REST client for planlab's API (used by scripts and the workbench).

Against a running ``planlab api`` (``docs/api.md`` has a fuller, tested example)::

    client = Client("http://127.0.0.1:8000")
    env = client.upload_environment("environments/a-away-from-goal.json")
    job = client.submit(planners=["astar_rr"], environment_id=env["id"])
    client.wait(job["id"])["status"]                      # 'succeeded'
    client.result(job["id"])["results"][0]["metrics"]

Every error the server answers becomes an :class:`ApiError` with the HTTP status and
the server's ``{"error": {"code", "message", "field"}}``.
"""

from __future__ import annotations

import json
import pathlib
import time
from typing import Any, Iterator

import httpx

TERMINAL_STATUSES = frozenset({"succeeded", "failed", "cancelled"})


class ApiError(Exception):
    """An error answer of the API: ``status`` (HTTP), ``code``, ``message``, ``field``."""

    def __init__(self, status: int, code: str, message: str, field: str | None = None):
        self.status = status
        self.code = code
        self.message = message
        self.field = field
        super().__init__(f"{status} {code}: {message}")


#: A job's event stream silent this long is dead (the server sends a keep-alive every 10 s).
EVENTS_SILENCE_S = 30.0


class Client:
    """planlab API client; ``token`` is sent as ``Authorization: Bearer`` when given."""

    def __init__(self, base_url: str, token: str | None = None, timeout: float = 30.0):
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self.base_url = base_url.rstrip("/")
        self._http = httpx.Client(base_url=self.base_url, headers=headers, timeout=timeout)

    def close(self) -> None:
        self._http.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- plumbing -------------------------------------------------------------

    def _request(self, method: str, path: str, **kwargs) -> httpx.Response:
        try:
            response = self._http.request(method, path, **kwargs)
        except httpx.TimeoutException as error:
            raise ApiError(0, "timeout", f"{method} {path}: {error}") from None
        except httpx.TransportError as error:
            raise ApiError(0, "unreachable", f"{method} {path}: {error}") from None
        if response.status_code >= 400:
            raise _api_error(response)
        return response

    def _json(self, method: str, path: str, **kwargs) -> Any:
        return self._request(method, path, **kwargs).json()

    # -- service --------------------------------------------------------------

    def healthz(self) -> dict:
        return self._json("GET", "/healthz")

    def readyz(self) -> dict:
        return self._json("GET", "/readyz")

    def planners(self) -> list[dict]:
        return self._json("GET", "/planners")

    # -- environments ---------------------------------------------------------

    def list_environments(self, offset: int = 0, limit: int = 50) -> dict:
        return self._json("GET", "/environments", params={"offset": offset, "limit": limit})

    def get_environment(self, env_id: str) -> dict:
        return self._json("GET", f"/environments/{env_id}")

    def upload_environment(self, environment: dict | str | pathlib.Path, **options) -> dict:
        """Store an environment: a dict is sent as JSON, a path as a multipart file upload.

        A path may be an environment file (``.json``, ``.geojson``), an SVG drawing or a
        ROS ``map_server`` map's ``.yaml`` (its ``image:`` is sent beside it).  ``options``
        of the two imports: ``name``, ``robot``, ``start``, ``goal`` (sent as JSON),
        ``scale``, ``units`` (SVG), ``unknown`` (ROS); see ``POST /environments``.
        """
        if isinstance(environment, dict):
            return self._json("POST", "/environments", json=environment)
        path = pathlib.Path(environment)
        form = {key: json.dumps(value) if key in ("robot", "start", "goal") else str(value)
                for key, value in options.items() if value is not None}
        files = {"file": (path.name, path.read_bytes(), "image/svg+xml" if path.suffix.lower() == ".svg" else
                          "application/yaml" if path.suffix.lower() in (".yaml", ".yml") else "application/json")}
        if path.suffix.lower() in (".yaml", ".yml"):
            image = next((line.split(":", 1)[1].strip().strip("'\"") for line in path.read_text().splitlines()
                          if line.strip().startswith("image:")), None)
            if image:
                image_path = path.parent / image
                files["image"] = (image_path.name, image_path.read_bytes(), "application/octet-stream")
        return self._json("POST", "/environments", files=files, data=form)

    def update_environment(self, env_id: str, environment: dict, if_match: int | None = None) -> dict:
        headers = {"If-Match": str(if_match)} if if_match is not None else {}
        return self._json("PUT", f"/environments/{env_id}", json=environment, headers=headers)

    def delete_environment(self, env_id: str) -> None:
        self._request("DELETE", f"/environments/{env_id}")

    # -- jobs -----------------------------------------------------------------

    def submit(
        self,
        *,
        planners: list[str],
        environment_id: str | None = None,
        environment: dict | None = None,
        grid: dict | None = None,
        queries: list[dict] | None = None,
        params: dict | None = None,
        cspace_mode: str = "exact",
    ) -> dict:
        body = _plan_body(planners, environment_id, environment, grid, queries, params, cspace_mode)
        return self._json("POST", "/jobs", json=body)

    def plan(
        self,
        *,
        planners: list[str],
        environment_id: str | None = None,
        environment: dict | None = None,
        grid: dict | None = None,
        queries: list[dict] | None = None,
        params: dict | None = None,
        cspace_mode: str = "exact",
        wait_ms: int = 2000,
    ) -> dict:
        """``POST /plan``: ``{"job", "result"}``; ``result`` is None when the job is still running
        after ``wait_ms`` (follow ``job`` with :meth:`wait` and :meth:`result`) or failed."""
        body = _plan_body(planners, environment_id, environment, grid, queries, params, cspace_mode) | {"wait_ms": wait_ms}
        response = self._request("POST", "/plan", json=body)
        data = response.json()
        return data if response.status_code == 200 else {"job": data, "result": None}

    def job(self, job_id: str) -> dict:
        return self._json("GET", f"/jobs/{job_id}")

    def jobs(self, status: str | None = None, environment_id: str | None = None) -> list[dict]:
        params = {k: v for k, v in (("status", status), ("environment_id", environment_id)) if v is not None}
        return self._json("GET", "/jobs", params=params)["items"]

    def wait(self, job_id: str, timeout: float = 300.0, poll: float = 0.2) -> dict:
        """Poll until the job ends; returns the final job object (raises ApiError on timeout)."""
        deadline = time.monotonic() + timeout
        while True:
            job = self.job(job_id)
            if job["status"] in TERMINAL_STATUSES:
                return job
            if time.monotonic() > deadline:
                raise ApiError(0, "timeout", f"job {job_id} still {job['status']} after {timeout:g} s")
            time.sleep(poll)

    def result(self, job_id: str) -> dict:
        return self._json("GET", f"/jobs/{job_id}/result")

    def cancel(self, job_id: str) -> dict:
        return self._json("DELETE", f"/jobs/{job_id}")

    def events(self, job_id: str, *, silence_s: float | None = EVENTS_SILENCE_S) -> Iterator[dict]:
        """The job's server-sent events, each a job object; ends with the job.

        The server writes at least a keep-alive every 10 s; a stream silent for
        ``silence_s`` seconds (default 30; None waits for ever) raises
        ``ApiError(0, "timeout")``, and a broken one ``ApiError(0, "unreachable")``.
        """
        timeout = httpx.Timeout(self._http.timeout.connect, read=silence_s, write=self._http.timeout.write,
                                pool=self._http.timeout.pool)
        try:
            with self._http.stream("GET", f"/jobs/{job_id}/events", timeout=timeout) as response:
                if response.status_code >= 400:
                    response.read()
                    raise _api_error(response)
                for line in response.iter_lines():
                    if line.startswith("data:"):
                        yield json.loads(line[5:])
        except httpx.TimeoutException as error:
            raise ApiError(0, "timeout", f"events of job {job_id}: silent for {silence_s} s ({error})") from None
        except httpx.TransportError as error:
            raise ApiError(0, "unreachable", f"events of job {job_id}: {error}") from None

    # -- benchmarks -----------------------------------------------------------

    def submit_benchmark(
        self,
        *,
        environment_ids: list[str] | None = None,
        queries: int = 10,
        seed: int = 0,
        resolutions: list[float] | None = None,
        theta_steps: int = 72,
    ) -> dict:
        body: dict[str, Any] = {"queries": queries, "seed": seed, "theta_steps": theta_steps}
        if environment_ids is not None:
            body["environment_ids"] = environment_ids
        if resolutions is not None:
            body["resolutions"] = resolutions
        return self._json("POST", "/benchmarks", json=body)

    # -- C-space --------------------------------------------------------------

    def build_cspace(
        self, env_id: str, *, resolution: float | None = None, theta_steps: int | None = None,
        cspace_mode: str = "exact",
    ) -> dict:
        """Build (or find cached) the C-space of a stored environment in the pool: the job (kind ``cspace``).

        Its result is the summary; afterwards :meth:`cspace_layer` and :meth:`cspace_summary`
        of the same grid are served from the cache.
        """
        body: dict[str, Any] = {"cspace_mode": cspace_mode}
        grid = _grid_params(resolution, theta_steps)
        if grid:
            body["grid"] = grid
        return self._json("POST", f"/environments/{env_id}/cspace/jobs", json=body)

    def cspace_layer(
        self, env_id: str, k: int, *, resolution: float | None = None, theta_steps: int | None = None,
        format: str = "json", cspace_mode: str = "exact",
    ) -> dict | bytes:
        """One θ-layer: run-length JSON (dict), or PNG bytes with ``format="png"``."""
        params = _grid_params(resolution, theta_steps) | {"format": format, "mode": cspace_mode}
        response = self._request("GET", f"/environments/{env_id}/cspace/layers/{k}", params=params)
        return response.content if format == "png" else response.json()

    def cspace_summary(self, env_id: str, *, resolution: float | None = None, theta_steps: int | None = None,
                       cspace_mode: str = "exact") -> dict:
        params = _grid_params(resolution, theta_steps) | {"mode": cspace_mode}
        return self._json("GET", f"/environments/{env_id}/cspace/summary", params=params)

    def wavefront_layer(
        self, env_id: str, k: int, *, goal: tuple[float, float, float], resolution: float | None = None,
        theta_steps: int | None = None,
    ) -> dict:
        params = _grid_params(resolution, theta_steps) | {"goal": ",".join(f"{v:g}" for v in goal)}
        return self._json("GET", f"/environments/{env_id}/wavefront/layers/{k}", params=params)


def _plan_body(planners, environment_id, environment, grid, queries, params, cspace_mode) -> dict[str, Any]:
    """The body of ``POST /jobs`` and ``POST /plan`` (fields left out when None)."""
    body: dict[str, Any] = {"planners": planners, "cspace_mode": cspace_mode}
    for key, value in (("environment_id", environment_id), ("environment", environment),
                       ("grid", grid), ("queries", queries), ("params", params)):
        if value is not None:
            body[key] = value
    return body


def _grid_params(resolution: float | None, theta_steps: int | None) -> dict:
    return {k: v for k, v in (("resolution", resolution), ("theta_steps", theta_steps)) if v is not None}


def _api_error(response: httpx.Response) -> ApiError:
    try:
        error = response.json()["error"]
        return ApiError(response.status_code, error.get("code", "error"), error.get("message", ""), error.get("field"))
    except (ValueError, KeyError, TypeError):
        return ApiError(response.status_code, "http_error", response.text[:500] or response.reason_phrase)
