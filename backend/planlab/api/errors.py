"""Every error leaves the API as ``{"error": {"code", "message", "field"}}``, never a trace.

Also the ASGI guards that run before any route: the bearer token for writes (401), the
request body limit (413) and the nesting-depth limit of JSON bodies (422).
"""

from __future__ import annotations

import hmac
import logging

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from ..core.environment import check_json_depth, decode_json
from ..core.errors import InvalidInput
from ..service.errors import Conflict, NotFound, ServiceError, TooBusy, TooLarge, Unavailable, refine

log = logging.getLogger("planlab.api")


class UnsupportedMediaType(ServiceError):
    code = "unsupported_media_type"


STATUS = {NotFound: 404, Conflict: 409, TooLarge: 413, UnsupportedMediaType: 415, TooBusy: 429, Unavailable: 503}
HTTP_CODES = {400: "bad_request", 401: "unauthorized", 404: "not_found", 405: "method_not_allowed",
              406: "not_acceptable", 413: "too_large", 415: "unsupported_media_type", 422: "invalid_input"}
WRITE_METHODS = frozenset({"POST", "PUT", "DELETE", "PATCH"})


def error_response(status: int, code: str, message: str, field: str | None = None, headers=None) -> JSONResponse:
    return JSONResponse({"error": {"code": code, "message": message, "field": field}}, status_code=status,
                        headers=headers)


def service_error_response(error: ServiceError) -> JSONResponse:
    status = next((s for cls, s in STATUS.items() if isinstance(error, cls)), 422)
    headers = {"Retry-After": "1"} if status in (429, 503) else None
    return error_response(status, error.code, error.message, error.field, headers)


def _location(loc) -> str | None:
    parts = [str(p) for p in loc if p not in ("body", "query", "path", "header")]
    return ".".join(parts) or None


def install_error_handlers(app: FastAPI) -> None:
    @app.exception_handler(ServiceError)
    async def _service(request: Request, error: ServiceError):
        return service_error_response(error)

    @app.exception_handler(InvalidInput)
    async def _invalid(request: Request, error: InvalidInput):
        return service_error_response(refine(error))

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, error: RequestValidationError):
        first = error.errors()[0] if error.errors() else {"loc": (), "msg": "invalid request"}
        field = _location(first.get("loc", ()))
        message = f"{field}: {first.get('msg')}" if field else str(first.get("msg"))
        return error_response(422, "invalid_input", message, field)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, error: StarletteHTTPException):
        return error_response(error.status_code, HTTP_CODES.get(error.status_code, "http_error"), str(error.detail),
                              headers=getattr(error, "headers", None))

    @app.exception_handler(Exception)
    async def _internal(request: Request, error: Exception):
        log.exception("unhandled error on %s %s", request.method, request.url.path)
        return error_response(500, "internal", "internal error; the server log has the details")


class _BodyTooLarge(Exception):
    pass


def is_json_media_type(content_type: str | None) -> bool:
    """``application/json``, ``application/<anything>+json`` (e.g. ``geo+json``), or none given (read as JSON)."""
    media_type = (content_type or "").split(";", 1)[0].strip().lower()
    return media_type in ("", "application/json") or (media_type.startswith("application/") and media_type.endswith("+json"))


def bearer_token(authorization: str) -> str | None:
    """The credentials of an ``Authorization: Bearer <token>`` header; the scheme is case-insensitive (RFC 7235)."""
    scheme, _, credentials = authorization.strip().partition(" ")
    return credentials.strip() if scheme.lower() == "bearer" else None


def authorized(authorization: str | None, token: str | None) -> bool:
    """Whether an ``Authorization`` header value carries ``token`` (always, when no token is configured).

    The one check of the token: the guard of writes and the reads that would compute use it.
    """
    if not token:
        return True
    given = bearer_token(authorization or "") or ""
    return hmac.compare_digest(given.encode(), token.encode())


def token_required(reason: str) -> JSONResponse:
    """401 ``unauthorized``: ``reason`` says why this request needs the token."""
    return error_response(401, "unauthorized", f"{reason}: it needs Authorization: Bearer <token>", "Authorization",
                          {"WWW-Authenticate": "Bearer"})


class GuardMiddleware:
    """Refuse unauthenticated writes (401), bodies over ``max_body_bytes`` (413) and JSON nested too deep (422)."""

    def __init__(self, app, *, max_body_bytes: int, token: str | None):
        self.app = app
        self.max_body_bytes = max_body_bytes
        self.token = token

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}
        if scope["method"] in WRITE_METHODS and not authorized(headers.get("authorization"), self.token):
            return await token_required("this request writes")(scope, receive, send)
        length = headers.get("content-length")
        if length is not None and length.isdigit() and int(length) > self.max_body_bytes:
            return await self._too_large(scope, receive, send)
        received = 0
        started = False

        async def limited_receive():
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_body_bytes:
                    raise _BodyTooLarge
            return message

        async def tracking_send(message):
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        if scope["method"] in WRITE_METHODS and is_json_media_type(headers.get("content-type")):
            # JSON bodies are read whole here (the limit above bounds them) so that their depth is
            # checked before any parser, FastAPI's included, recurses into them.
            try:
                body = await _read_body(limited_receive)
            except _BodyTooLarge:
                return await self._too_large(scope, receive, send)
            try:
                check_json_depth(body, "body")
            except InvalidInput as error:
                return await error_response(422, "invalid_input", str(error), error.field)(scope, receive, send)
            limited_receive = _replay(body, receive)
        try:
            await self.app(scope, limited_receive, tracking_send)
        except _BodyTooLarge:
            if not started:
                await self._too_large(scope, receive, send)

    async def _too_large(self, scope, receive, send):
        response = error_response(413, "too_large", f"request body over the limit of {self.max_body_bytes:,} bytes", "body")
        await response(scope, receive, send)


async def _read_body(receive) -> bytes:
    chunks: list[bytes] = []
    while True:
        message = await receive()
        if message["type"] != "http.request":  # the client went away: nothing to answer
            break
        chunks.append(message.get("body", b""))
        if not message.get("more_body", False):
            break
    return b"".join(chunks)


def _replay(body: bytes, receive):
    """A ``receive`` that hands the app the body read already, then waits as the server's would."""
    pending = True

    async def replay():
        nonlocal pending
        if pending:
            pending = False
            return {"type": "http.request", "body": body, "more_body": False}
        return await receive()

    return replay


def parse_json_body(raw: bytes, field: str = "body"):
    """The decoded JSON document of a body or an uploaded file; :class:`InvalidInput` naming ``field``."""
    return decode_json(raw, field)
