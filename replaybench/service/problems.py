"""Errors as RFC 9457 problem details (``application/problem+json``), and request size limits.

A user's mistake is always a 4xx with a message: domain errors map by class, validation errors
to 422, unknown paths to 404; only a bug is a 500, and it says so without a traceback."""

from __future__ import annotations

import logging

from fastapi import FastAPI, HTTPException, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from sqlalchemy.exc import DataError
from starlette.exceptions import HTTPException as StarletteHTTPException

from replaybench.core.errors import (
    CancelledError,
    ConfigError,
    CorruptRecordingError,
    InputFormatError,
    NotFoundError,
    ReplaybenchError,
)

__all__ = ["problem", "install_error_handlers", "BodyLimitMiddleware", "PROBLEM_JSON"]

log = logging.getLogger(__name__)
PROBLEM_JSON = "application/problem+json"
_STATUS = (
    (NotFoundError, 404),
    (CancelledError, 409),
    (CorruptRecordingError, 422),
    (InputFormatError, 422),
    (ConfigError, 422),
)
_TITLES = {
    400: "Bad request",
    401: "Unauthorized",
    403: "Forbidden",
    404: "Not found",
    405: "Method not allowed",
    409: "Conflict",
    411: "Length required",
    413: "Content too large",
    415: "Unsupported media type",
    416: "Range not satisfiable",
    422: "Unprocessable content",
    500: "Internal error",
}


def problem(status: int, detail: str, headers: dict | None = None, **extra) -> JSONResponse:
    body = {"type": "about:blank", "title": _TITLES.get(status, "Error"), "status": status, "detail": detail}
    body.update(extra)
    return JSONResponse(body, status_code=status, media_type=PROBLEM_JSON, headers=headers)


def _status_of(exc: ReplaybenchError) -> int:
    explicit = getattr(exc, "status_code", None)
    if isinstance(explicit, int):
        return explicit
    for cls, status in _STATUS:
        if isinstance(exc, cls):
            return status
    return 400


def install_error_handlers(app: FastAPI) -> None:
    @app.exception_handler(ReplaybenchError)
    async def _domain(request: Request, exc: ReplaybenchError):
        return problem(_status_of(exc), str(exc))

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError):
        errors = []
        for err in exc.errors()[:10]:
            loc = ".".join(str(p) for p in err.get("loc", ()))
            errors.append({"field": loc, "message": err.get("msg", "")})
        detail = "; ".join(f"{e['field']}: {e['message']}" for e in errors) or "invalid request"
        return problem(422, detail, errors=errors)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: HTTPException):
        return problem(exc.status_code, str(exc.detail), headers=getattr(exc, "headers", None))

    @app.exception_handler(DataError)
    async def _unstorable(request: Request, exc: DataError):
        # the database refused a value of the request (PostgreSQL: a NUL character in a text, a
        # number out of its column's range): the client's data, not a server fault
        log.warning("%s %s: database rejected a value: %s", request.method, request.url.path, exc.orig)
        return problem(422, "a value of the request cannot be stored (e.g. a NUL character in a text)")

    @app.exception_handler(Exception)
    async def _bug(request: Request, exc: Exception):
        log.exception("internal error on %s %s", request.method, request.url.path)
        return problem(500, f"internal error ({type(exc).__name__}); see the server log")


class BodyLimitMiddleware:
    """Reject bodies above a limit (413), by Content-Length up front and by counting streamed
    bytes. Upload chunk requests (PATCH on an upload) get the larger chunk limit."""

    def __init__(self, app, max_bytes: int, max_chunk_bytes: int) -> None:
        self.app, self.max_bytes, self.max_chunk_bytes = app, max_bytes, max_chunk_bytes

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        is_chunk = scope["method"] in ("PATCH", "PUT") and "/uploads/" in scope["path"]
        limit = self.max_chunk_bytes if is_chunk else self.max_bytes
        length = dict(scope["headers"]).get(b"content-length")
        if length is not None and (not length.isdigit() or int(length) > limit):
            return await self._reject(scope, receive, send, limit)
        seen = 0

        async def limited_receive():
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > limit:
                    raise _TooLargeError()
            return message

        try:
            await self.app(scope, limited_receive, send)
        except _TooLargeError:
            await self._reject(scope, receive, send, limit)

    async def _reject(self, scope, receive, send, limit: int) -> None:
        response = problem(413, f"request body larger than {limit} bytes")
        await response(scope, receive, send)


class _TooLargeError(Exception):
    pass
