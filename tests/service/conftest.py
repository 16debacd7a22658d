"""A service on a temporary storage root, with the fake pipeline and a thread executor."""

import os
import sys
from pathlib import Path

import pytest

CAMPAIGN_TESTS = Path(__file__).resolve().parents[1] / "campaign"
if str(CAMPAIGN_TESTS) not in sys.path:
    sys.path.insert(0, str(CAMPAIGN_TESTS))
os.environ["PYTHONPATH"] = os.pathsep.join(
    p for p in (str(CAMPAIGN_TESTS), os.environ.get("PYTHONPATH", "")) if p
)


from pg_cluster import pg_url, postgres  # noqa: E402, F401 - fixtures


@pytest.fixture(params=["sqlite", pytest.param("postgresql", marks=pytest.mark.slow)])
def service(request, tmp_path):
    """(client, tokens by scope, settings), on SQLite and on PostgreSQL (a throwaway cluster; the
    second pass over every API and UI test is marked slow: ``-m 'not slow'`` leaves it out)."""
    from fastapi.testclient import TestClient
    from service_helpers import service_settings

    from replaybench.service.app import create_app
    from replaybench.service.auth import create_token

    over = {"database_url": request.getfixturevalue("pg_url")} if request.param == "postgresql" else {}
    settings = service_settings(tmp_path, **over)
    app = create_app(settings)
    with TestClient(app) as client:
        toks = {s: create_token(app.state.repo, s, f"t-{s}")[1] for s in ("read", "run", "admin")}
        yield client, toks, settings
