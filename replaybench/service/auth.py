"""Bearer tokens: random secrets shown once, stored only as their sha256; scopes
read < run < admin (a higher scope includes the lower ones). The web UI sends the same token
from an HttpOnly cookie set by the login page."""

from __future__ import annotations

import hashlib
import secrets
import time

from fastapi import Depends, HTTPException, Request
from fastapi.concurrency import run_in_threadpool
from sqlalchemy import select

from replaybench.campaign.repository import Repository, tokens
from replaybench.core.errors import ConfigError

__all__ = ["SCOPES", "COOKIE", "hash_token", "create_token", "require", "Principal", "cached_lookup"]

SCOPES = ("read", "run", "admin")
COOKIE = "rb_token"
TOKEN_PREFIX = "rb_"
TOKEN_CACHE_S = 5.0  # a looked-up token is trusted this long without asking the database


class Principal:
    __slots__ = ("name", "scope", "token_id")

    def __init__(self, token_id: str, name: str, scope: str) -> None:
        self.token_id, self.name, self.scope = token_id, name, scope

    def allows(self, scope: str) -> bool:
        return SCOPES.index(self.scope) >= SCOPES.index(scope)


def hash_token(token: str) -> str:
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def create_token(repo: Repository, scope: str, name: str = "") -> tuple[str, str]:
    """A new token with ``scope``; returns (token id, secret). Only the hash is stored."""
    if scope not in SCOPES:
        raise ConfigError(f"scope {scope!r} is not one of {', '.join(SCOPES)}")
    if len(name) > tokens.c.name.type.length or "\x00" in name:
        raise ConfigError(f"token name must be at most {tokens.c.name.type.length} characters, without NUL")
    secret = TOKEN_PREFIX + secrets.token_urlsafe(32)
    token_id = secrets.token_hex(6)
    with repo.tx(write=True) as c:
        repo.insert(
            c,
            tokens,
            id=token_id,
            name=name or scope,
            token_hash=hash_token(secret),
            scope=scope,
            created_at=time.time(),
        )
    return token_id, secret


def _lookup(repo: Repository, secret: str) -> Principal | None:
    with repo.tx() as c:
        row = c.execute(
            select(tokens.c.id, tokens.c.name, tokens.c.scope).where(
                tokens.c.token_hash == hash_token(secret)
            )
        ).first()
    return Principal(row.id, row.name, row.scope) if row else None


def cached_lookup(app, secret: str) -> Principal | None:
    """:func:`_lookup` behind a short cache (``TOKEN_CACHE_S``); revocation through this
    process clears it at once, through another process it takes effect within the TTL."""
    key = hash_token(secret)
    hit = app.state.token_cache.get(key)
    now = time.monotonic()
    if hit is not None and hit[1] > now:
        return hit[0]
    principal = _lookup(app.state.repo, secret)
    if principal is not None:
        if len(app.state.token_cache) > 10_000:
            app.state.token_cache.clear()
        app.state.token_cache[key] = (principal, now + TOKEN_CACHE_S)
    return principal


def _secret(request: Request) -> str | None:
    header = request.headers.get("authorization", "")
    if header:
        kind, _, value = header.partition(" ")
        if kind.lower() != "bearer" or not value.strip():
            raise HTTPException(
                401, "Authorization header must be 'Bearer <token>'", headers={"WWW-Authenticate": "Bearer"}
            )
        return value.strip()
    return request.cookies.get(COOKIE)


def require(scope: str):
    """Dependency: the caller's token must exist (401) and carry ``scope`` or higher (403)."""

    async def dependency(request: Request) -> Principal:
        secret = _secret(request)
        if not secret:
            raise HTTPException(
                401,
                "a bearer token is required (Authorization: Bearer <token>)",
                headers={"WWW-Authenticate": "Bearer"},
            )
        hit = request.app.state.token_cache.get(hash_token(secret))
        if hit is not None and hit[1] > time.monotonic():
            principal = hit[0]
        else:
            principal = await run_in_threadpool(cached_lookup, request.app, secret)
        if principal is None:
            raise HTTPException(401, "unknown or revoked token", headers={"WWW-Authenticate": "Bearer"})
        if not principal.allows(scope):
            raise HTTPException(403, f"this token has scope {principal.scope!r}; {scope!r} is required")
        return principal

    dependency.__name__ = f"require_{scope}"
    return Depends(dependency)
