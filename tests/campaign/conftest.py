"""Shared fixtures: the fake pipeline is importable by module name in worker processes too.

``repo`` is parametrized over both supported databases: SQLite (WAL) and PostgreSQL on a
throwaway cluster (:mod:`pg_cluster`, started once per session, a new database per test)."""

import os
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))
os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(HERE), os.environ.get("PYTHONPATH", "")) if p)

from pg_cluster import pg_url, postgres  # noqa: E402, F401 - fixtures


@pytest.fixture(params=["sqlite", "postgresql"])
def db_url(request, tmp_path):
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'db.sqlite'}"
    return request.getfixturevalue("pg_url")


@pytest.fixture()
def repo(db_url):
    from replaybench.campaign.repository import Repository

    r = Repository(db_url)
    r.create_schema()
    yield r
    r.dispose()
