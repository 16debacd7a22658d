"""What one run is: the inputs that fully determine its result, and its stable id."""

from __future__ import annotations

import functools
import hashlib
import json
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

from replaybench import __version__

__all__ = ["RunSpec", "canonical_json", "code_digest", "source_digest"]

# the packages whose code determines a run's result (not the service, CLI or campaign planner)
_RESULT_PACKAGES = (
    "core", "dsp", "kernels", "gnss", "synth", "impair", "receiver", "scoring", "pipeline", "store",
)


def canonical_json(obj: Any) -> str:
    """Key-sorted, whitespace-free JSON: the same inputs always give the same text."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


@functools.lru_cache(maxsize=1)
def code_digest() -> str:
    """sha256 of the source of every package that determines a run's result (paths and bytes), with
    the release version: a finished run is reused only by the code that produced it, also between
    commits, in a work tree with local changes, or where no git metadata exists (an installed wheel)."""
    return source_digest(Path(__file__).resolve().parents[1])


def source_digest(root: Path) -> str:
    """sha256 of the release version and the ``*.py`` files of ``_RESULT_PACKAGES`` under ``root``."""
    h = hashlib.sha256(__version__.encode())
    for pkg in _RESULT_PACKAGES:
        for f in sorted((root / pkg).rglob("*.py")):
            h.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


class RunSpec(BaseModel):
    """One scenario run: a recording (existing, or synthesized from ``scenario``), impairments
    applied in order while streaming, a receiver mode with config overrides, a scoring window."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str = Field(min_length=1, max_length=200)
    scenario: dict | None = None
    recording: str | None = None
    impairments: list[dict] = Field(default_factory=list)
    receiver: dict = Field(default_factory=lambda: {"mode": "scalar"})
    score: dict = Field(default_factory=dict)
    seed: int | None = Field(default=None, ge=0, lt=2**63)  # None: the scenario's own seed (or 0)
    duration_s: float | None = Field(default=None, gt=0)
    base_dir: str | None = None  # directory that relative paths in ``scenario`` are resolved against

    @model_validator(mode="after")
    def _one_source(self) -> RunSpec:
        if (self.scenario is None) == (self.recording is None):
            raise ValueError("give exactly one of 'scenario' (to synthesize) or 'recording' (a .mcap path)")
        return self

    def run_id(self) -> str:
        """Stable 16-hex-digit id: sha256 of every input plus the code (``code_digest``)."""
        payload = self.model_dump(exclude={"name"})
        payload["code_version"] = code_digest()
        return hashlib.sha256(canonical_json(payload).encode()).hexdigest()[:16]
