"""Exception handlers: library errors become 4xx, nothing leaks a traceback.

Every error body has FastAPI's shape, ``{"detail": ...}``; a 422 lists
``{"loc": [...], "msg": ..., "type": ...}`` items whose ``loc`` names the field.
"""

from __future__ import annotations

import logging
import uuid
from collections.abc import Sequence
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from ur5core.errors import UnknownNameError, UR5Error

log = logging.getLogger("ur5studio.api")

__all__ = [
    "BodyLimitMiddleware",
    "FieldError",
    "NotFoundError",
    "QueueFullError",
    "error_body",
    "install_exception_handlers",
]


class FieldError(ValueError):
    """Bad value of request field(s): answered 422, each item's ``loc`` naming the field.

    ``FieldError(loc, msg)`` for one field; ``FieldError.from_errors(items)`` for several
    (e.g. a pydantic ``ValidationError`` raised for an in-process caller).
    """

    def __init__(self, loc: Sequence[str | int], msg: str, kind: str = "value_error") -> None:
        self.details: list[dict[str, object]] = [{"loc": list(loc), "msg": msg, "type": kind}]
        super().__init__(self._text())

    @classmethod
    def from_errors(cls, errors: Sequence[dict[str, object]]) -> FieldError:
        items = _jsonable_errors(errors)
        if not items:
            items = [{"loc": ["body"], "msg": "invalid", "type": "value_error"}]
        err = cls(items[0]["loc"], str(items[0]["msg"]))  # type: ignore[arg-type]
        err.details = items
        err.args = (err._text(),)
        return err

    @property
    def loc(self) -> list[str | int]:
        return self.details[0]["loc"]  # type: ignore[return-value]

    def _text(self) -> str:
        return "; ".join(
            f"{'.'.join(str(p) for p in d['loc'])}: {d['msg']}"  # type: ignore[attr-defined]
            for d in self.details
        )

    def to_detail(self) -> list[dict[str, object]]:
        return self.details


class NotFoundError(LookupError):
    """An unknown id (run, controller, scenario): answered 404."""


class QueueFullError(RuntimeError):
    """The run queue is full: answered 429 with ``Retry-After``."""

    def __init__(self, msg: str, retry_after: int = 2) -> None:
        super().__init__(msg)
        self.retry_after = retry_after


class StoreError(RuntimeError):
    """The run store cannot accept writes (disk full, read-only, unopenable): answered 503,
    or 507 when the disk is (nearly) full; the message says why."""

    def __init__(self, msg: str, status_code: int = 503) -> None:
        super().__init__(msg)
        self.status_code = status_code


class StoreCorruptError(RuntimeError):
    """A run's stored data cannot be decoded: answered 409 with the reason."""


class ConflictError(RuntimeError):
    """The run is not in a state the request needs (e.g. cancel a finished run): 409."""


#: FastAPI's 400 detail when reading the body fails with anything but a JSON syntax error.
_FASTAPI_BODY_PARSE_ERROR = "There was an error parsing the body"


def _jsonable_errors(errors: Sequence[dict[str, object]]) -> list[dict[str, object]]:
    # Pydantic puts the raw input and exception objects in "input"/"ctx"; keep them short and
    # JSON-safe (a NaN input would otherwise break the JSON encoder).
    out = []
    for e in errors:
        item: dict[str, object] = {
            "loc": list(e.get("loc", ())),  # type: ignore[call-overload]
            "msg": str(e.get("msg", "")),
            "type": str(e.get("type", "value_error")),
        }
        out.append(item)
    return out


#: The exception classes :func:`error_body` answers with a 4xx/5xx of their own.
_MAPPED = (FieldError, NotFoundError, QueueFullError, StoreError, StoreCorruptError,
           ConflictError, UR5Error)  # fmt: skip


def error_body(exc: BaseException, where: str) -> tuple[int, dict[str, Any], dict[str, str] | None]:
    """``(status, body, headers)`` of the answer to ``exc``: the exception handlers' and a
    background job's (:mod:`app.jobs`), so a job fails with the status its request would get.

    Anything not listed (a bug, not bad input) is a 500 that leaks nothing: logged with
    ``where`` and an ``error_id`` the client can quote."""
    if isinstance(exc, FieldError):
        return 422, {"detail": exc.to_detail()}, None
    if isinstance(exc, NotFoundError):
        return 404, {"detail": str(exc)}, None
    if isinstance(exc, QueueFullError):
        return 429, {"detail": str(exc)}, {"Retry-After": str(exc.retry_after)}
    if isinstance(exc, StoreError):
        return exc.status_code, {"detail": str(exc)}, {"Retry-After": "30"}
    if isinstance(exc, StoreCorruptError | ConflictError):
        return 409, {"detail": str(exc)}, None
    if isinstance(exc, UnknownNameError):
        return 404, {"detail": str(exc)}, None
    if isinstance(exc, UR5Error):
        item = {"loc": ["body"], "msg": str(exc), "type": type(exc).__name__}
        return 422, {"detail": [item]}, None
    error_id = uuid.uuid4().hex[:12]
    log.exception("internal error %s on %s", error_id, where, exc_info=exc)
    return 500, {"detail": "internal error", "error_id": error_id}, None


def install_exception_handlers(app: FastAPI) -> None:
    """Register the handlers on ``app``."""

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        return JSONResponse({"detail": _jsonable_errors(exc.errors())}, status_code=422)

    async def _mapped(request: Request, exc: Exception) -> JSONResponse:
        status, body, headers = error_body(exc, f"{request.method} {request.url.path}")
        return JSONResponse(body, status_code=status, headers=headers)

    for cls in _MAPPED:
        app.add_exception_handler(cls, _mapped)  # type: ignore[arg-type]

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        if exc.status_code == 400 and exc.detail == _FASTAPI_BODY_PARSE_ERROR:
            # A body the JSON decoder gives up on (e.g. nested too deep) is malformed JSON,
            # answered like any other: 422 with loc ["body"].
            msg = "JSON could not be parsed (nested too deep or not decodable)"
            return JSONResponse(
                {"detail": [{"loc": ["body"], "msg": msg, "type": "json_invalid"}]},
                status_code=422,
            )
        return JSONResponse(
            {"detail": exc.detail}, status_code=exc.status_code, headers=exc.headers
        )

    app.add_exception_handler(Exception, _mapped)  # type: ignore[arg-type]


class BodyLimitMiddleware:
    """Pure ASGI middleware: a request body above ``max_bytes`` is a JSON 413.

    Starlette's own limit (``FastAPI(max_body_size=...)``) answers plain text whenever the
    request declared a too large ``Content-Length``; this one answers like every other error,
    ``{"detail": [{"loc": ["body"], ...}]}``. A declared length is refused before the body is
    read; a chunked body is counted while the endpoint reads it.
    """

    def __init__(self, app: Any, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    def _detail(self) -> list[dict[str, object]]:
        msg = f"request body larger than {self.max_bytes} bytes"
        return [{"loc": ["body"], "msg": msg, "type": "content_too_large"}]

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = None
        for name, value in scope.get("headers", ()):
            if name == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = None
        if declared is not None and declared > self.max_bytes:
            response = JSONResponse({"detail": self._detail()}, status_code=413)
            await response(scope, receive, send)
            return
        received = 0

        async def receive_limited() -> Any:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_bytes:
                    raise StarletteHTTPException(413, detail=self._detail())
            return message

        await self.app(scope, receive_limited, send)
