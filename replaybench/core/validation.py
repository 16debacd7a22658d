"""pydantic validation errors → one line a user can act on: where (the field path) and what."""

from __future__ import annotations

from collections.abc import Collection

from pydantic import ValidationError

__all__ = ["field_path", "describe_validation_error"]


def field_path(loc: tuple, prefix: str = "", skip: Collection[str] = ()) -> str:
    """``('signals', 'cn0_dbhz')`` → ``signals.cn0_dbhz``, list indices as ``[i]``; ``skip`` drops the
    discriminator tags pydantic inserts into the location of tagged unions."""
    path = prefix
    for part in loc:
        if isinstance(part, str) and part in skip:
            continue
        if isinstance(part, int):
            path += f"[{part}]"
        else:
            path += f".{part}" if path else str(part)
    return path or "(top level)"


def describe_validation_error(exc: ValidationError, prefix: str = "", *, limit: int = 3,
                              skip: Collection[str] = ()) -> str:
    """The first ``limit`` errors as ``field 'path': message`` joined by ``; `` (+N more)."""
    errs = exc.errors()
    parts = [f"field '{field_path(e['loc'], prefix, skip)}': {e['msg'].removeprefix('Value error, ')}"
             for e in errs[:limit]]
    more = f" (+{len(errs) - limit} more)" if len(errs) > limit else ""
    return "; ".join(parts) + more
