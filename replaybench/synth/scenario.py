"""Scenario YAML: the frozen, strict pydantic model of one synthesized recording.

```yaml
name: static-example
seed: 7
duration_s: 90
start_gps: 2022-01-01T12:00:00      # GPS time (ISO 8601 or WEEK:TOW)
nav: scenarios/data/brdc0010.22n    # RINEX nav, path relative to the YAML file
frontend: {sample_rate_hz: 4.0e6, if_freq_hz: 0.0, bandwidth_hz: 2.5e6, sample_format: ci16}
trajectory: {type: static, position: [45.0625, 7.6622, 250.0]}   # lat deg, lon deg, h m
environment: {type: open-sky}
signals: {cn0_dbhz: 45, iono: true, tropo: true, elevation_mask_deg: 5}
sensors: {imu: {grade: consumer-mems}, odometer: {}, visual: {}}
clock: {bias_s: 1.0e-4, drift_ppm: 0.05}
```

Unknown keys are errors, except ``impairments``, ``receiver`` and ``score``, which later
stages of the bench read (accepted as-is here). Every validation error names its field."""

from __future__ import annotations

import datetime as _dt
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from replaybench.core.constants import F_L1_HZ
from replaybench.core.errors import ConfigError
from replaybench.core.gpstime import parse_gps_time
from replaybench.core.validation import describe_validation_error
from replaybench.synth.clock import ClockConfig
from replaybench.synth.environment import EnvironmentConfig, OpenSkyConfig
from replaybench.synth.sensors import SensorsConfig
from replaybench.synth.trajectory import TrajectoryConfig

__all__ = ["FrontendConfig", "SignalsConfig", "Scenario", "load_scenario", "parse_scenario",
           "SYNTH_FORMATS", "MAX_DURATION_S"]

SYNTH_FORMATS = ("ci8", "ci16", "cf32", "cpacked2", "i8", "i16", "packed2")  # what the generator writes
_NATIVE_BITS = {"ci8": 8, "ci16": 16, "cf32": 32, "cpacked2": 2, "i8": 8, "i16": 16, "packed2": 2}
MAX_DURATION_S = 4 * 3600.0  # one broadcast ephemeris per satellite is used throughout


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class FrontendConfig(_Frozen):
    """Receiver front end. ``bandwidth_hz`` is the two-sided (complex baseband) bandwidth of
    the zero-phase FIR front-end filter (``filter_taps`` taps, Hamming window); None or ≥
    sample rate disables it. Real formats (i8, i16, packed2) sample the real IF signal: the
    filter is then the band-pass centred on ``if_freq_hz``. ``full_scale_sigma`` is the AGC
    target for ≥ 8-bit formats: full scale = that many σ of the filtered noise per component
    (4 → σ = 1/4 of full scale);
    2-bit formats use the optimum step of replaybench.dsp.quantize instead."""

    sample_rate_hz: float = Field(gt=0.0, le=100e6)
    if_freq_hz: float = 0.0
    bandwidth_hz: float | None = Field(None, gt=0.0)
    sample_format: Literal["ci8", "ci16", "cf32", "cpacked2", "i8", "i16", "packed2"] = "ci16"
    bits: int | None = Field(None, ge=2, le=32)
    center_freq_hz: float = F_L1_HZ
    filter_taps: int = Field(15, ge=1, le=255)
    full_scale_sigma: float = Field(4.0, gt=0.5, le=64.0)

    @model_validator(mode="after")
    def _check(self) -> FrontendConfig:
        khz = self.sample_rate_hz / 1000.0
        if abs(khz - round(khz)) > 1e-9 * khz or round(khz) < 1100:
            raise ValueError(f"sample_rate_hz must be a whole number of kHz and >= 1.1 MHz (an integer "
                             f"number of samples per 1 ms code period), got {self.sample_rate_hz}")
        if abs(self.if_freq_hz) >= self.sample_rate_hz / 2:
            raise ValueError(f"if_freq_hz must lie within ±sample_rate_hz/2, got {self.if_freq_hz}")
        if self.sample_format in ("i8", "i16", "packed2"):
            half_bw = (self.bandwidth_hz or 2.046e6) / 2.0
            if not (self.if_freq_hz >= half_bw and self.if_freq_hz + half_bw <= self.sample_rate_hz / 2):
                raise ValueError(f"real sampling ({self.sample_format}) needs bandwidth_hz/2 <= if_freq_hz "
                                 "<= sample_rate_hz/2 - bandwidth_hz/2 (the band must not fold over 0 Hz)")
        if self.filter_taps % 2 == 0:
            raise ValueError(f"filter_taps must be odd (zero-phase filter), got {self.filter_taps}")
        native = _NATIVE_BITS[self.sample_format]
        if self.bits is not None and (self.bits > native or (native == 2 and self.bits != 2)
                                      or (native == 32 and self.bits != 32)):
            raise ValueError(f"bits={self.bits} does not fit sample_format {self.sample_format}")
        return self

    @property
    def effective_bits(self) -> int:
        return self.bits or _NATIVE_BITS[self.sample_format]

    @property
    def is_real(self) -> bool:
        """Real IF sampling (i8, i16, packed2) rather than complex baseband/IF."""
        return self.sample_format in ("i8", "i16", "packed2")

    @property
    def samples_per_ms(self) -> int:
        return round(self.sample_rate_hz / 1000.0)


class SignalsConfig(_Frozen):
    """GPS L1 C/A signals. ``cn0_dbhz`` is the C/N0 at the antenna output (before the front-end
    filter) of a satellite at zenith; lower satellites get
    cn0_dbhz − elevation_loss_db·(1 − sin el)² (antenna gain pattern and path), a PRN listed in
    ``cn0_overrides_dbhz`` gets its own value at every elevation."""

    cn0_dbhz: float = Field(45.0, ge=0.0, le=70.0)
    elevation_loss_db: float = Field(6.0, ge=0.0, le=40.0)
    cn0_overrides_dbhz: dict[int, float] = Field(default_factory=dict)
    iono: bool = True
    tropo: bool = True
    elevation_mask_deg: float = Field(5.0, ge=-10.0, le=80.0)
    prns: list[int] | None = None  # only these PRNs (None: all healthy ones in view)
    exclude_prns: list[int] = Field(default_factory=list)
    noise: bool = True  # False: noise-free signal (tests)
    nav_data: bool = True  # False: no data modulation (tests)

    @field_validator("cn0_overrides_dbhz")
    @classmethod
    def _check_overrides(cls, v: dict[int, float]) -> dict[int, float]:
        for prn, cn0 in v.items():
            if not 1 <= prn <= 32 or not 0.0 <= cn0 <= 70.0:
                raise ValueError(f"PRN {prn}: {cn0} dB-Hz; PRNs must be 1..32 and C/N0 0..70 dB-Hz")
        return v

    @field_validator("prns", "exclude_prns")
    @classmethod
    def _check_prns(cls, v):
        if v is not None and any(not 1 <= p <= 32 for p in v):
            raise ValueError(f"PRNs must be 1..32, got {v}")
        return v


class Scenario(_Frozen):
    """One lab scenario (module docstring)."""

    name: str = Field(min_length=1, max_length=200)
    description: str = ""
    seed: int = Field(ge=0, le=2**63 - 1)
    duration_s: float = Field(gt=0.0, le=MAX_DURATION_S)
    start_gps: str
    nav: str
    frontend: FrontendConfig
    trajectory: TrajectoryConfig
    environment: EnvironmentConfig = Field(default_factory=OpenSkyConfig)
    signals: SignalsConfig = Field(default_factory=SignalsConfig)
    sensors: SensorsConfig = Field(default_factory=SensorsConfig)
    clock: ClockConfig = Field(default_factory=ClockConfig)
    # read by later stages of the bench; accepted as-is here
    impairments: Any = None
    receiver: Any = None
    score: Any = None

    @field_validator("start_gps", mode="before")
    @classmethod
    def _start(cls, v):
        if isinstance(v, _dt.datetime):  # YAML turns unquoted ISO timestamps into datetimes
            return v.replace(tzinfo=None).isoformat()
        if isinstance(v, _dt.date):
            return _dt.datetime(v.year, v.month, v.day).isoformat()
        if not isinstance(v, str):
            raise ValueError("start_gps must be an ISO 8601 GPS time or WEEK:TOW")
        try:
            parse_gps_time(v)
        except ConfigError as exc:
            raise ValueError(str(exc)) from None
        return v

    @property
    def start_gps_ns(self) -> int:
        return parse_gps_time(self.start_gps)

    def nav_path(self, base_dir: Path | str) -> Path:
        """The RINEX nav file: absolute, or relative to the directory of the YAML file."""
        p = Path(self.nav)
        return p if p.is_absolute() else Path(base_dir) / p


_UNION_TAGS = {"static", "waypoints", "kart-loop", "urban-grid", "open-sky", "mask", "urban-canyon"}


def parse_scenario(data: dict, source: str = "<scenario>", *, duration_s: float | None = None,
                   seed: int | None = None) -> Scenario:
    """Validate a scenario mapping; ``duration_s``/``seed`` override the file's values."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: a scenario is a YAML mapping, got {type(data).__name__}")
    data = dict(data)
    if duration_s is not None:
        data["duration_s"] = duration_s
    if seed is not None:
        data["seed"] = seed
    if isinstance(data.get("start_gps"), _dt.datetime):
        data["start_gps"] = data["start_gps"].replace(tzinfo=None).isoformat()
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(f"{source}: {describe_validation_error(exc, skip=_UNION_TAGS)}") from None


def load_scenario(path, *, duration_s: float | None = None, seed: int | None = None) -> tuple[Scenario, str]:
    """Read and validate a scenario YAML file; returns (scenario, the file's text)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"scenario file {p} does not exist") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: not valid YAML: {exc}") from None
    return parse_scenario(data, str(p), duration_s=duration_s, seed=seed), text

