"""Job state in a database through SQLAlchemy 2 (Core): SQLite in WAL mode by default,
PostgreSQL by URL. Tables: runs, campaigns, campaign_runs, recordings, uploads, baselines, tokens.

Every state change of a run is one conditional UPDATE (``... WHERE state = 'running' AND
attempt = :a``), so two engines, or an engine and a late worker, can never both complete a run;
``completions`` counts the transitions to ``done`` and stays at 1.

Write transactions (``tx(write=True)``) run one at a time on both databases: SQLite takes its
write lock at ``BEGIN IMMEDIATE``, PostgreSQL a transaction-scoped advisory lock, so a
read-then-write (a submission checking which runs exist before inserting them) never races another
writer. Reads never wait for writers (WAL; MVCC). Sizes are 64-bit (``BigInteger``)."""

from __future__ import annotations

import itertools
import json
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from sqlalchemy import (
    BigInteger,
    Boolean,
    Column,
    Float,
    ForeignKey,
    Integer,
    MetaData,
    String,
    Table,
    Text,
    create_engine,
    event,
    func,
    insert,
    select,
    update,
)
from sqlalchemy.engine import Connection, Engine
from sqlalchemy.exc import ArgumentError, OperationalError

from replaybench.core.errors import ConfigError

__all__ = [
    "Repository",
    "metadata",
    "runs",
    "campaigns",
    "campaign_runs",
    "recordings",
    "uploads",
    "baselines",
    "tokens",
    "RUN_STATES",
    "TERMINAL_STATES",
]

WRITE_LOCK_KEY = 0x7265706C6179  # pg_advisory_xact_lock key of write transactions ("replay")
RUN_STATES = ("queued", "running", "done", "failed", "cancelled")
TERMINAL_STATES = ("done", "failed", "cancelled")

metadata = MetaData()

runs = Table(
    "runs",
    metadata,
    Column("run_id", String(32), primary_key=True),
    Column("name", String(300), nullable=False),
    Column("spec_json", Text, nullable=False),
    Column("state", String(16), nullable=False, index=True),
    Column("attempt", Integer, nullable=False, default=0),
    Column("progress", Float, nullable=False, default=0.0),
    Column("message", String(300), nullable=False, default=""),
    Column("lease_owner", String(64)),
    Column("lease_expires_at", Float),
    Column("cancel_requested", Boolean, nullable=False, default=False),
    Column("error", Text),
    Column("metrics_json", Text),
    Column("files_json", Text),
    Column("completions", Integer, nullable=False, default=0),
    Column("created_at", Float, nullable=False),
    Column("started_at", Float),
    Column("finished_at", Float),
)
campaigns = Table(
    "campaigns",
    metadata,
    Column("id", String(32), primary_key=True),
    Column("name", String(300), nullable=False),
    Column("spec_json", Text, nullable=False),
    Column("idempotency_key", String(200), unique=True),
    Column("request_hash", String(64)),
    Column("cancelled", Boolean, nullable=False, default=False),
    Column("created_at", Float, nullable=False),
    Column("created_by", String(100)),
)
campaign_runs = Table(
    "campaign_runs",
    metadata,
    Column("campaign_id", String(32), ForeignKey("campaigns.id"), primary_key=True),
    Column("run_id", String(32), ForeignKey("runs.run_id"), primary_key=True),
    Column("key", String(400), nullable=False),
    Column("position", Integer, nullable=False),
    Column("axes_json", Text, nullable=False, default="{}"),
)
recordings = Table(
    "recordings",
    metadata,
    Column("id", String(32), primary_key=True),
    Column("name", String(300), nullable=False),
    Column("size_bytes", BigInteger, nullable=False),  # 64 bits: PostgreSQL's INTEGER stops at 2 GiB
    Column("sha256", String(64)),
    Column("info_json", Text),
    Column("created_at", Float, nullable=False),
)
uploads = Table(
    "uploads",
    metadata,
    Column("id", String(32), primary_key=True),
    Column("name", String(300), nullable=False),
    Column("size_bytes", BigInteger, nullable=False),  # 64 bits: PostgreSQL's INTEGER stops at 2 GiB
    Column("sha256", String(64)),
    Column("state", String(16), nullable=False),  # open | complete | rejected
    Column("recording_id", String(32)),
    Column("error", Text),
    Column("created_at", Float, nullable=False),
)
baselines = Table(
    "baselines",
    metadata,
    Column("name", String(200), primary_key=True),
    Column("run_id", String(32), ForeignKey("runs.run_id"), nullable=False),
    Column("metrics_json", Text, nullable=False),
    Column("note", Text, nullable=False, default=""),
    Column("created_at", Float, nullable=False),
)
tokens = Table(
    "tokens",
    metadata,
    Column("id", String(32), primary_key=True),
    Column("name", String(100), nullable=False),
    Column("token_hash", String(64), nullable=False, unique=True),
    Column("scope", String(16), nullable=False),
    Column("created_at", Float, nullable=False),
    Column("last_used_at", Float),
)


def _sqlite_pragmas(engine: Engine) -> None:
    @event.listens_for(engine, "connect")
    def _connect(dbapi_conn, _record) -> None:
        dbapi_conn.isolation_level = None  # SQLAlchemy emits BEGIN itself (below)
        cur = dbapi_conn.cursor()
        cur.execute("PRAGMA journal_mode=WAL")
        cur.execute("PRAGMA synchronous=NORMAL")
        cur.execute("PRAGMA busy_timeout=30000")
        cur.execute("PRAGMA foreign_keys=ON")
        cur.close()

    @event.listens_for(engine, "begin")
    def _begin(conn) -> None:
        # writers take the write lock up front so a read-then-write never deadlocks on upgrade
        conn.exec_driver_sql("BEGIN IMMEDIATE" if conn.get_execution_options().get("rb_write") else "BEGIN")


def _postgresql_write_lock(engine: Engine) -> None:
    @event.listens_for(engine, "begin")
    def _begin(conn) -> None:
        # the same discipline as SQLite's BEGIN IMMEDIATE: write transactions run one at a time,
        # so a read-then-write (submission's check-then-insert of runs) cannot race another writer
        # (under READ COMMITTED both would insert and one would fail on the primary key)
        if conn.get_execution_options().get("rb_write"):
            conn.exec_driver_sql(f"SELECT pg_advisory_xact_lock({WRITE_LOCK_KEY})")


def make_engine(url: str) -> Engine:
    """An engine for ``url`` (``sqlite:///path.db`` or ``postgresql+psycopg://...``)."""
    try:
        if url.startswith("sqlite"):
            engine = create_engine(url, connect_args={"check_same_thread": False, "timeout": 30})
            _sqlite_pragmas(engine)
            return engine
        engine = create_engine(url, pool_pre_ping=True)
        if engine.dialect.name == "postgresql":
            _postgresql_write_lock(engine)
        return engine
    except (ArgumentError, ImportError) as exc:
        raise ConfigError(f"database URL {url!r} is not usable: {exc}") from None


class Repository:
    """The database of one service (or one CLI campaign directory)."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.engine = make_engine(url)
        self._generation = 0
        self._writes = itertools.count(1)
        self._gen_lock = threading.Lock()

    @property
    def generation(self) -> int:
        """Bumped after every write transaction of this process commits: a cache of a read made
        at generation g is current while the generation is still g (writers in other processes
        are not seen; callers bound that staleness with a TTL)."""
        return self._generation

    def create_schema(self) -> None:
        try:
            metadata.create_all(self.engine)
        except OperationalError as exc:
            raise ConfigError(f"cannot open the database {self.url}: {exc.orig}") from None

    def dispose(self) -> None:
        self.engine.dispose()

    @contextmanager
    def tx(self, write: bool = False) -> Iterator[Connection]:
        """A transaction; ``write=True`` takes the write lock at BEGIN on SQLite."""
        with self.engine.connect() as conn:
            if write:
                conn = conn.execution_options(rb_write=True)
            with conn.begin():
                yield conn
        if write:
            with self._gen_lock:
                self._generation = next(self._writes)

    @contextmanager
    def _reading(self, c: Connection | None) -> Iterator[Connection]:
        """``c`` when the caller has a transaction open, else a new read transaction."""
        if c is not None:
            yield c
            return
        with self.tx() as conn:
            yield conn

    # -- runs --------------------------------------------------------------------------------------
    def get_run(self, run_id: str) -> dict | None:
        return self.select_one(runs, run_id=run_id)

    def list_runs(self, state: str | None = None, limit: int = 200) -> list[dict]:
        q = select(runs).order_by(runs.c.created_at.desc()).limit(limit)
        if state:
            q = q.where(runs.c.state == state)
        with self.tx() as c:
            return [dict(r) for r in c.execute(q).mappings()]

    def set_run(self, c: Connection, run_id: str, *, where: dict[str, Any] | None = None, **values) -> bool:
        """Conditional update of one run; True when the row matched ``where``."""
        q = update(runs).where(runs.c.run_id == run_id)
        for col, val in (where or {}).items():
            q = q.where(runs.c[col].in_(val) if isinstance(val, tuple | list) else runs.c[col] == val)
        return c.execute(q.values(**values)).rowcount == 1

    def complete_run(self, run_id: str, attempt: int | None, metrics: dict, files: dict) -> bool:
        """running/queued → done exactly once (the result directory is already in place)."""
        where: dict[str, Any] = {"state": ("running", "queued")}
        if attempt is not None:
            where["attempt"] = attempt
        with self.tx(write=True) as c:
            return self.set_run(
                c,
                run_id,
                where=where,
                state="done",
                progress=1.0,
                message="done",
                metrics_json=json.dumps(metrics),
                files_json=json.dumps(files),
                completions=runs.c.completions + 1,
                lease_owner=None,
                lease_expires_at=None,
                finished_at=time.time(),
                error=None,
            )

    # -- campaigns ---------------------------------------------------------------------------------
    def get_campaign(self, campaign_id: str, c: Connection | None = None) -> dict | None:
        with self._reading(c) as conn:
            row = conn.execute(select(campaigns).where(campaigns.c.id == campaign_id)).mappings().first()
        return dict(row) if row else None

    def campaign_by_key(self, key: str) -> dict | None:
        return self.select_one(campaigns, idempotency_key=key)

    def list_campaigns(self, limit: int = 100) -> list[dict]:
        return self.select_all(campaigns, limit=limit)

    def campaign_runs(self, campaign_id: str, c: Connection | None = None) -> list[dict]:
        """The campaign's runs in matrix order, each with its key and axes."""
        q = (
            select(campaign_runs.c.key, campaign_runs.c.axes_json, runs)
            .join(runs, runs.c.run_id == campaign_runs.c.run_id)
            .where(campaign_runs.c.campaign_id == campaign_id)
            .order_by(campaign_runs.c.position)
        )
        with self._reading(c) as conn:
            return [dict(r) for r in conn.execute(q).mappings()]

    def campaign_counts(self, campaign_id: str, c: Connection | None = None) -> tuple[dict[str, int], float]:
        """Run counts per state and the summed progress of the campaign's runs."""
        q = (
            select(runs.c.state, func.count(), func.sum(runs.c.progress))
            .join(campaign_runs, runs.c.run_id == campaign_runs.c.run_id)
            .where(campaign_runs.c.campaign_id == campaign_id)
            .group_by(runs.c.state)
        )
        with self._reading(c) as conn:
            rows = conn.execute(q).all()
        counts = {s: 0 for s in RUN_STATES}
        progress = 0.0
        for state, n, p in rows:
            counts[state] = int(n)
            progress += n if state in TERMINAL_STATES else float(p or 0.0)
        return counts, progress

    def insert(self, c: Connection, table: Table, **values) -> None:
        c.execute(insert(table).values(**values))

    def select_one(self, table: Table, **where) -> dict | None:
        q = select(table)
        for col, val in where.items():
            q = q.where(table.c[col] == val)
        with self.tx() as c:
            row = c.execute(q).mappings().first()
        return dict(row) if row else None

    def select_all(self, table: Table, order_by: str = "created_at", limit: int = 500) -> list[dict]:
        with self.tx() as c:
            q = select(table).order_by(table.c[order_by].desc()).limit(limit)
            return [dict(r) for r in c.execute(q).mappings()]
