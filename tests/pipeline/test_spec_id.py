"""A run's id: the same inputs and code give the same id; other code gives another one, so a finished
run is reused only by the code that produced it."""

import shutil
from pathlib import Path

from replaybench.pipeline import spec as spec_mod
from replaybench.pipeline.spec import RunSpec, code_digest, source_digest

PACKAGE = Path(spec_mod.__file__).resolve().parents[1]


def _tree(root: Path) -> Path:
    for rel in ("receiver/pvt.py", "scoring/metrics.py", "service/app.py", "cli/__init__.py"):
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(PACKAGE / rel, root / rel)
    return root


def test_id_is_stable_and_ignores_the_name():
    a = RunSpec(name="a", scenario={"duration_s": 10}, seed=3)
    b = RunSpec(name="b", scenario={"duration_s": 10}, seed=3)
    assert a.run_id() == b.run_id() and len(a.run_id()) == 16
    assert RunSpec(name="a", scenario={"duration_s": 10}, seed=4).run_id() != a.run_id()


def test_code_digest_is_the_installed_package_source():
    assert code_digest() == source_digest(PACKAGE)


def test_a_change_to_result_code_changes_the_digest_and_service_code_does_not(tmp_path):
    root = _tree(tmp_path / "pkg")
    before = source_digest(root)
    with (root / "service" / "app.py").open("a") as f:
        f.write("\n# a UI change\n")
    with (root / "cli" / "__init__.py").open("a") as f:
        f.write("\n# a CLI change\n")
    assert source_digest(root) == before
    with (root / "receiver" / "pvt.py").open("a") as f:
        f.write("\n# a receiver change\n")
    changed = source_digest(root)
    assert changed != before
    (root / "scoring" / "new_metric.py").write_text("X = 1\n")
    assert source_digest(root) != changed


def test_the_id_follows_the_code(monkeypatch):
    spec = RunSpec(name="a", scenario={"duration_s": 10})
    first = spec.run_id()
    monkeypatch.setattr(spec_mod, "code_digest", lambda: "another code")
    assert spec.run_id() != first
