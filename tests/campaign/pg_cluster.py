"""A throwaway PostgreSQL cluster for tests: ``initdb`` into a temporary directory, ``pg_ctl start``
listening only on a unix socket in that directory (no TCP port, so nothing can clash), one fresh
database per test, ``pg_ctl stop`` and removal at the end.

The server binaries come from ``PATH`` or Debian's ``/usr/lib/postgresql/<version>/bin``. PostgreSQL
refuses to run as root; as root the server commands run as the ``postgres`` system user (Debian's
package creates it) through ``runuser``. When the binaries are absent the tests are skipped with
the reason, except under CI (``CI`` set), where a missing server is a failure: CI installs the
Debian ``postgresql`` package (``.ci/run``).

Conftests import the fixtures ``postgres`` (the session's cluster) and ``pg_url`` (a new database
per test) from here."""

from __future__ import annotations

import os
import pwd
import secrets
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

__all__ = ["PostgresCluster", "find_bindir", "cluster_or_skip", "postgres", "pg_url"]

DEBIAN_BINDIRS = "/usr/lib/postgresql"
SERVER_USER = "postgres"  # the account the server runs as when the tests run as root
START_TIMEOUT_S = 60


def find_bindir() -> Path | None:
    """The directory holding ``initdb`` and ``pg_ctl``, newest Debian version first; None if absent."""
    on_path = shutil.which("initdb")
    if on_path and shutil.which("pg_ctl"):
        return Path(on_path).resolve().parent
    versions = sorted(
        Path(DEBIAN_BINDIRS).glob("*/bin/initdb"),
        key=lambda p: [int(x) for x in p.parent.parent.name.split(".") if x.isdigit()],
    )
    return versions[-1].parent if versions else None


class PostgresCluster:
    """One server on a unix socket under a temporary directory; :meth:`url` of a new database."""

    def __init__(self, bindir: Path) -> None:
        self.bindir = bindir
        self.root = Path(tempfile.mkdtemp(prefix="rb-pg-"))  # short: socket paths are <= 107 bytes
        self.data = self.root / "data"
        self.log = self.root / "server.log"
        self._as_user: list[str] = []
        if os.geteuid() == 0:
            try:
                user = pwd.getpwnam(SERVER_USER)
            except KeyError:
                raise RuntimeError(
                    f"running as root, and PostgreSQL refuses root: create the {SERVER_USER!r} user "
                    "(the Debian postgresql package does) or run the tests as a normal user"
                ) from None
            os.chown(self.root, user.pw_uid, user.pw_gid)
            self._as_user = ["runuser", "-u", SERVER_USER, "--"]
        self.started = False

    def _run(self, *cmd: str) -> None:
        proc = subprocess.run(
            [*self._as_user, *cmd], capture_output=True, text=True, timeout=START_TIMEOUT_S, check=False
        )
        if proc.returncode != 0:
            log = self.log.read_text(errors="replace")[-2000:] if self.log.exists() else ""
            raise RuntimeError(
                f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr.strip()[-2000:]}\n{log}"
            )

    def start(self) -> PostgresCluster:
        self._run(
            str(self.bindir / "initdb"),
            "-D", str(self.data),
            "-U", SERVER_USER,
            "--auth=trust",
            "--encoding=UTF8",
            "--no-sync",
        )  # fmt: skip
        options = " ".join(
            [
                f"-k {self.root}",
                "-c listen_addresses=''",
                "-c fsync=off",  # a throwaway cluster: durability is not under test
                "-c synchronous_commit=off",
                "-c full_page_writes=off",
                "-c max_connections=200",
            ]
        )
        self._run(
            str(self.bindir / "pg_ctl"), "start", "-w", "-t", str(START_TIMEOUT_S),
            "-D", str(self.data), "-l", str(self.log), "-o", options,
        )  # fmt: skip
        self.started = True
        return self

    def stop(self) -> None:
        try:
            if self.started:
                self._run(str(self.bindir / "pg_ctl"), "stop", "-w", "-m", "fast", "-D", str(self.data))
                self.started = False
        finally:
            shutil.rmtree(self.root, ignore_errors=True)

    def _admin(self, sql: str) -> None:
        import psycopg

        with psycopg.connect(host=str(self.root), user=SERVER_USER, dbname="postgres", autocommit=True) as c:
            c.execute(sql)

    def create_database(self) -> str:
        name = "rb_" + secrets.token_hex(6)
        self._admin(f"CREATE DATABASE {name}")
        return name

    def drop_database(self, name: str) -> None:
        self._admin(f"DROP DATABASE IF EXISTS {name} WITH (FORCE)")

    def url(self, dbname: str) -> str:
        """A SQLAlchemy URL (psycopg 3 driver) over the unix socket."""
        return f"postgresql+psycopg://{SERVER_USER}@/{dbname}?host={self.root}"


def cluster_or_skip() -> PostgresCluster:
    """A started cluster; skips when the server binaries are absent (fails under CI)."""
    bindir = find_bindir()
    if bindir is None:
        reason = (
            "PostgreSQL server binaries (initdb, pg_ctl) not found on PATH or under "
            f"{DEBIAN_BINDIRS}/*/bin; install Debian's postgresql package"
        )
        if os.environ.get("CI"):
            pytest.fail(reason + " (CI must run the PostgreSQL tests)")
        pytest.skip(reason)
    cluster = PostgresCluster(bindir)
    try:
        return cluster.start()
    except BaseException:
        cluster.stop()
        raise


@pytest.fixture(scope="session")
def postgres():
    """The session's cluster (conftests import this fixture)."""
    cluster = cluster_or_skip()
    yield cluster
    cluster.stop()


@pytest.fixture()
def pg_url(postgres):
    """The URL of a new, empty database on the session's cluster (dropped afterwards)."""
    name = postgres.create_database()
    yield postgres.url(name)
    postgres.drop_database(name)
