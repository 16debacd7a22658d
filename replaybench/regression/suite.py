"""Regression suites: a directory of case files (or one file with a ``cases:`` list).

A case is a run (as in a campaign) plus the metrics it guards::

    name: open-sky-scalar
    scenario: ../open-sky-kart.yaml     # synthesis scenario file (relative to this file) or a mapping
    duration_s: 60
    receiver: {mode: scalar}
    impairments: []
    score: {window_s: [10, 60]}
    guard:
      hpe_p95_m: {max_increase_m: 0.5}
      availability_pct: {min: 99}
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from replaybench.core.errors import ConfigError, InputFormatError, NotFoundError
from replaybench.core.validation import describe_validation_error
from replaybench.pipeline.spec import RunSpec
from replaybench.regression.guards import Guard

__all__ = ["RegressionCase", "Suite", "load_suite", "apply_overrides"]


class RegressionCase(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    scenario: str | dict | None = None
    recording: str | None = None
    impairments: list[dict] = Field(default_factory=list)
    receiver: dict = Field(default_factory=lambda: {"mode": "scalar"})
    score: dict = Field(default_factory=dict)
    seed: int | None = Field(default=None, ge=0)
    duration_s: float | None = Field(default=None, gt=0)
    guard: dict[str, Guard] = Field(min_length=1)
    source: str = ""  # file the case came from (set by the loader)

    def run_spec(self) -> RunSpec:
        """The run this case executes, with scenario files loaded and paths resolved."""
        base = Path(self.source).parent if self.source else Path.cwd()
        scenario, base_dir = self.scenario, None
        if isinstance(scenario, str):
            path = (base / scenario).resolve()
            scenario = _read_yaml(path)
            base_dir = str(path.parent)
        elif isinstance(scenario, dict):
            base_dir = str(base.resolve())
        recording = str((base / self.recording).resolve()) if self.recording else None
        try:
            return RunSpec(name=self.name, scenario=scenario, recording=recording,
                           impairments=self.impairments, receiver=self.receiver, score=self.score,
                           seed=self.seed, duration_s=self.duration_s, base_dir=base_dir)
        except ValidationError as exc:
            what = describe_validation_error(exc, limit=1)
            raise ConfigError(f"regression case {self.name}: {what}") from None


class Suite(BaseModel):
    model_config = ConfigDict(frozen=True)

    name: str
    path: str
    cases: list[RegressionCase]


def _read_yaml(path: Path) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise NotFoundError(f"{path} does not exist") from None
    except OSError as exc:
        raise InputFormatError(f"cannot read {path}: {exc.strerror}") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark else ""
        raise InputFormatError(f"{path}{where}: malformed YAML") from None


def _case(data: Any, source: Path) -> RegressionCase:
    if not isinstance(data, dict):
        raise InputFormatError(f"{source}: a regression case must be a mapping")
    try:
        return RegressionCase(**data, source=str(source))
    except ValidationError as exc:
        raise ConfigError(f"{source}: {describe_validation_error(exc, limit=1)}") from None
    except TypeError as exc:
        raise ConfigError(f"{source}: {exc}") from None


def load_suite(path: str | Path) -> Suite:
    """A directory of ``*.yaml`` cases, or one YAML file with ``cases:`` (a campaign-like file)."""
    path = Path(path)
    if path.is_dir():
        files = sorted(path.glob("*.yaml"))
        if not files:
            raise NotFoundError(f"suite {path} has no *.yaml case files")
        cases = [_case(_read_yaml(f), f) for f in files]
        name = path.name
    elif path.is_file():
        data = _read_yaml(path)
        if not isinstance(data, dict) or not isinstance(data.get("cases"), list):
            raise InputFormatError(f"{path}: a suite file needs a 'cases:' list")
        cases = [_case(c, path) for c in data["cases"]]
        name = str(data.get("name") or path.stem)
    else:
        raise NotFoundError(f"suite {path} does not exist")
    names = [c.name for c in cases]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ConfigError(f"suite {path}: duplicate case names {sorted(dup)}")
    return Suite(name=name, path=str(path), cases=cases)


def apply_overrides(spec: RunSpec, overrides: list[str]) -> RunSpec:
    """``KEY=VALUE`` with a dotted key into the run (``receiver.dll_bw_hz=0.05``); VALUE is YAML."""
    data = spec.model_dump()
    for item in overrides:
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--set needs KEY=VALUE, got {item!r}")
        try:
            value = yaml.safe_load(raw)
        except yaml.YAMLError:
            raise ConfigError(f"--set {key}: value {raw!r} is not valid YAML") from None
        node = data
        parts = key.split(".")
        for p in parts[:-1]:
            if not isinstance(node.get(p), dict):
                node[p] = {}
            node = node[p]
        node[parts[-1]] = value
    try:
        return RunSpec(**data)
    except ValidationError as exc:
        raise ConfigError(f"--set: {describe_validation_error(exc, limit=1)}") from None
