"""Campaign spec: a matrix of sources (recordings or synthesis scenarios) × impairment sets ×
quantization × receiver modes, with per-cell overrides and exclusions.

YAML shape (``scenarios/campaigns/*.yaml``)::

    name: jamming-sweep
    seed: 1
    duration_s: 30
    sources:                       # axis "source"
      - scenario: open_sky.yaml    # a file (relative to the campaign file, or a built-in name)
      - recording: drive.mcap      # an existing recording
    impairments:                   # axis "impairments": named sets of steps applied in order
      clean: []
      cw20: [{type: cw, jn_db: 20, freq_offset_hz: 1000}]
    quantization: [null, 2]        # axis "quantization": none, or bits (a quantize step appended)
    receivers: [scalar, {mode: tc, name: tc-narrow, dll_bw_hz: 1}]   # axis "receiver"
    score: {window_s: [5, 30]}
    overrides:                     # applied to every cell whose labels match
      - match: {impairments: cw20, receiver: scalar}
        receiver: {pll_bw_hz: 10}
    exclude:
      - {quantization: q2, receiver: tc-narrow}
    guards:                        # metrics a regression run checks (issue 9), per source label too
      hpe_p95_m: {max_increase_m: 0.5}
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from replaybench.core.errors import ConfigError
from replaybench.core.validation import describe_validation_error

__all__ = [
    "AXES",
    "RECEIVER_MODES",
    "MAX_RUNS",
    "SourceSpec",
    "Override",
    "CampaignSpec",
    "load_campaign",
    "campaign_from_mapping",
    "quantization_label",
    "receiver_label",
]

AXES = ("source", "impairments", "quantization", "receiver")
RECEIVER_MODES = ("scalar", "tc", "tc-ms", "utc", "utc-ms", "gnss-sdr")
MAX_RUNS = 2000  # one campaign may not expand into more runs than this


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class SourceSpec(_Frozen):
    """One value of the source axis: a synthesis scenario (file or inline mapping) or a recording."""

    name: str | None = Field(default=None, min_length=1, max_length=100)
    scenario: str | dict[str, Any] | None = None
    recording: str | None = Field(default=None, min_length=1)
    guards: dict[str, dict[str, float]] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _one(self) -> SourceSpec:
        if (self.scenario is None) == (self.recording is None):
            raise ValueError("each source needs exactly one of 'scenario' or 'recording'")
        return self

    def label(self, index: int) -> str:
        if self.name:
            return self.name
        if isinstance(self.scenario, str):
            return Path(self.scenario).stem
        if self.recording is not None:
            return Path(self.recording).stem
        return f"source{index}"


class Override(_Frozen):
    """Settings merged into every run whose axis labels equal all of ``match``."""

    match: dict[str, str] = Field(default_factory=dict)
    receiver: dict[str, Any] = Field(default_factory=dict)
    score: dict[str, Any] = Field(default_factory=dict)
    impairments: list[dict[str, Any]] = Field(default_factory=list)  # appended after the set's steps
    seed: int | None = Field(default=None, ge=0)
    duration_s: float | None = Field(default=None, gt=0)

    @field_validator("match")
    @classmethod
    def _axes(cls, v: dict[str, str]) -> dict[str, str]:
        bad = sorted(set(v) - set(AXES))
        if bad:
            raise ValueError(f"unknown axis {bad[0]!r} in match; axes are {', '.join(AXES)}")
        return v


def quantization_label(bits: int | None) -> str:
    return "none" if bits is None else f"q{bits}"


def receiver_label(receiver: dict[str, Any]) -> str:
    return str(receiver.get("name") or receiver["mode"])


def _step_ok(step: dict[str, Any], where: str) -> None:
    if not isinstance(step.get("type"), str) or not step["type"]:
        raise ValueError(f"{where}: every impairment step needs a 'type' (e.g. cw, wideband, chirp)")


class CampaignSpec(_Frozen):
    """A whole campaign; see the module docstring for the YAML form."""

    name: str = Field(min_length=1, max_length=200)
    description: str = ""
    seed: int = Field(default=0, ge=0, lt=2**63)
    duration_s: float | None = Field(default=None, gt=0)
    sources: list[SourceSpec] = Field(min_length=1, max_length=200)
    impairments: dict[str, list[dict[str, Any]]] = Field(default_factory=lambda: {"clean": []})
    quantization: list[int | None] = Field(default_factory=lambda: [None], min_length=1)
    receivers: list[str | dict[str, Any]] = Field(default_factory=lambda: ["scalar"], min_length=1)
    score: dict[str, Any] = Field(default_factory=dict)
    overrides: list[Override] = Field(default_factory=list)
    exclude: list[dict[str, str]] = Field(default_factory=list)
    guards: dict[str, dict[str, float]] = Field(default_factory=dict)

    @field_validator("impairments")
    @classmethod
    def _impairments(cls, v: dict[str, list[dict[str, Any]]]) -> dict[str, list[dict[str, Any]]]:
        if not v:
            raise ValueError("give at least one impairment set (use {clean: []} for none)")
        for name, steps in v.items():
            for k, step in enumerate(steps):
                _step_ok(step, f"impairments.{name}[{k}]")
        return v

    @field_validator("quantization")
    @classmethod
    def _quant(cls, v: list[int | None]) -> list[int | None]:
        for bits in v:
            if bits is not None and not 1 <= bits <= 16:
                raise ValueError(f"quantization bits must be 1..16 or null, got {bits}")
        if len(set(v)) != len(v):
            raise ValueError("quantization values must be distinct")
        return v

    @field_validator("receivers")
    @classmethod
    def _receivers(cls, v: list[str | dict[str, Any]]) -> list[str | dict[str, Any]]:
        labels = []
        for item in v:
            rx = {"mode": item} if isinstance(item, str) else item
            if rx.get("mode") not in RECEIVER_MODES:
                raise ValueError(
                    f"receiver mode {rx.get('mode')!r} is not one of {', '.join(RECEIVER_MODES)}"
                )
            labels.append(receiver_label(rx))
        if len(set(labels)) != len(labels):
            raise ValueError("receivers must have distinct labels (give a 'name' to repeated modes)")
        return v

    @field_validator("exclude")
    @classmethod
    def _exclude(cls, v: list[dict[str, str]]) -> list[dict[str, str]]:
        for rule in v:
            bad = sorted(set(rule) - set(AXES))
            if bad or not rule:
                raise ValueError(f"exclude rules use the axes {', '.join(AXES)}; got {sorted(rule)}")
        return v

    @model_validator(mode="after")
    def _labels(self) -> CampaignSpec:
        labels = [s.label(k) for k, s in enumerate(self.sources)]
        if len(set(labels)) != len(labels):
            raise ValueError("sources must have distinct labels (give each a 'name')")
        n = len(self.sources) * len(self.impairments) * len(self.quantization) * len(self.receivers)
        if n > MAX_RUNS:
            raise ValueError(f"the matrix expands to {n} runs; at most {MAX_RUNS} are allowed per campaign")
        return self

    def receiver_dicts(self) -> list[dict[str, Any]]:
        return [{"mode": r} if isinstance(r, str) else dict(r) for r in self.receivers]


def campaign_from_mapping(data: Any, source: str = "campaign") -> CampaignSpec:
    """Validate a parsed mapping; raises ConfigError naming the field on any problem."""
    if not isinstance(data, dict):
        raise ConfigError(
            f"{source}: a campaign must be a mapping with name and sources, got {type(data).__name__}"
        )
    try:
        return CampaignSpec.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(f"{source}: {describe_validation_error(exc, limit=5)}") from None


def load_campaign(path: str | Path) -> CampaignSpec:
    """Read and validate a campaign YAML file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"campaign file {path} does not exist") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path} is not valid YAML: {exc}") from None
    return campaign_from_mapping(data, str(path))
