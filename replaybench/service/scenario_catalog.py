"""The catalogue of built-in scenarios and example campaigns shipped under ``scenarios/``."""

from __future__ import annotations

from pathlib import Path

import yaml

from replaybench.core.errors import ConfigError, NotFoundError

__all__ = ["list_scenarios", "get_scenario", "safe_name"]


def safe_name(name: str) -> str:
    """A scenario reference from a client must be a bare name: no path, no traversal."""
    if not name or "/" in name or "\\" in name or name.startswith("."):
        raise ConfigError(f"scenario {name!r}: give a built-in scenario name (see GET /api/v1/scenarios)")
    return name


def _summary(path: Path) -> dict:
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, OSError) as exc:
        return {"name": path.stem, "file": path.name, "error": str(exc)[:200]}
    data = data if isinstance(data, dict) else {}
    return {
        "name": path.stem,
        "file": path.name,
        "title": str(data.get("title", data.get("name", path.stem))),
        "description": str(data.get("description", ""))[:500],
    }


def list_scenarios(scenarios_dir: Path) -> list[dict]:
    if not scenarios_dir.is_dir():
        return []
    return [_summary(p) for p in sorted(scenarios_dir.glob("*.yaml"))]


def get_scenario(scenarios_dir: Path, name: str) -> dict:
    path = scenarios_dir / f"{safe_name(name).removesuffix('.yaml')}.yaml"
    if not path.is_file():
        raise NotFoundError(f"no built-in scenario {name!r}")
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    return {"name": path.stem, "file": path.name, "scenario": data}
