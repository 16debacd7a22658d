"""Receiver configuration: one frozen pydantic model, every field with its unit in the name.

Bad values raise ``ConfigError`` naming the field and the allowed range; nothing is clamped."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from replaybench.core.errors import ConfigError

__all__ = ["AcquisitionConfig", "TrackingConfig", "PvtConfig", "ReceiverConfig", "load_receiver_config"]

_FROZEN = ConfigDict(frozen=True, extra="forbid")


class AcquisitionConfig(BaseModel):
    """FFT parallel code-phase search (receiver/acquisition.py)."""

    model_config = _FROZEN
    coherent_ms: int = Field(1, ge=1, le=10)  # coherent integration T [ms]
    noncoherent_count: int = Field(8, ge=1, le=100)  # K, non-coherent sums of |.|^2
    doppler_max_hz: float = Field(5000.0, gt=0.0, le=50_000.0)  # search ±doppler_max_hz around the centre
    doppler_bin_hz: float | None = Field(None, gt=0.0)  # None → 2/(3T)
    pfa: float = Field(1e-3, gt=0.0, lt=1.0)  # false-alarm probability over the whole search grid
    fine_step_hz: float = Field(25.0, gt=0.0)  # fine Doppler grid step
    # second test (SoftGNSS/PocketSDR style): highest / second highest correlation peak
    min_peak_ratio: float = Field(2.0, ge=1.0)
    hot_doppler_window_hz: float = Field(600.0, gt=0.0)  # ± search around the predicted Doppler (hot)
    reacq_interval_s: float = Field(5.0, gt=0.0)  # idle-channel re-acquisition period [s]
    # re-acquisition searches deeper than the first cold search (weak satellites, ~3 dB more gain)
    reacq_coherent_ms: int = Field(2, ge=1, le=10)
    reacq_noncoherent_count: int = Field(10, ge=1, le=100)
    # hot start: satellites predicted above the horizon but not acquired are searched again first
    # with a long search (T = 10 ms × 8 non-coherent: 81 ms of a block, ~10 dB more than the first
    # 1 ms × 8 search, enough for 30 dB-Hz), at most weak_prns_per_attempt PRNs every
    # weak_interval_s; a PRN missed n times waits weak_interval_s·2^(n−1), at most
    # weak_interval_max_s. Centred on the predicted Doppler plus the receiver clock drift measured
    # on the tracked satellites, ± weak_doppler_window_hz (± hot_doppler_window_hz before any track).
    weak_coherent_ms: int = Field(10, ge=1, le=10)
    weak_noncoherent_count: int = Field(8, ge=1, le=100)
    weak_interval_s: float = Field(2.0, gt=0.0)
    weak_interval_max_s: float = Field(16.0, gt=0.0)
    weak_prns_per_attempt: int = Field(4, ge=1, le=32)
    weak_doppler_window_hz: float = Field(150.0, gt=0.0)
    # fine Doppler step of the long search: its tracking starts without FLL assist (too noisy at
    # 30 dB-Hz, tracking.fll_min_cn0_dbhz), so the PLL must pull in from this error
    weak_fine_step_hz: float = Field(5.0, gt=0.0)

    @model_validator(mode="after")
    def _check_weak_interval(self) -> AcquisitionConfig:
        if self.weak_interval_max_s < self.weak_interval_s:
            raise ValueError(
                f"weak_interval_max_s ({self.weak_interval_max_s}) must be >= weak_interval_s "
                f"({self.weak_interval_s})"
            )
        return self


class TrackingConfig(BaseModel):
    """Code and carrier loops (receiver/tracking/)."""

    model_config = _FROZEN
    pll_bw_hz: float = Field(15.0, gt=0.0, le=100.0)
    pll_bw_narrow_hz: float = Field(10.0, gt=0.0, le=100.0)  # after bit sync (20 ms coherent)
    pll_order: Literal[2, 3] = 2
    fll_bw_hz: float = Field(10.0, ge=0.0, le=100.0)  # FLL assist during pull-in (0 disables)
    # no FLL assist when acquisition reads a C/N0 below this: a 1-ms FLL's frequency jitter
    # (Kaplan & Hegarty eq. 5.101: ~45 Hz rms for 10 Hz at 30 dB-Hz) exceeds the PLL's pull-in range
    fll_min_cn0_dbhz: float = Field(33.0, ge=0.0, le=60.0)
    dll_bw_hz: float = Field(2.0, gt=0.0, le=20.0)
    dll_bw_narrow_hz: float = Field(0.5, gt=0.0, le=20.0)
    early_late_chips: float = Field(0.5, gt=0.0, le=1.0)  # early-to-late spacing (total) [chips]
    pull_in_s: float = Field(0.3, gt=0.0, le=10.0)  # FLL-assisted pull-in duration
    coherent_ms_after_bitsync: int = Field(20, ge=1, le=20)
    # C/N0 below this for lost_lock_s → loss. 21 dB-Hz: a 25 dB-Hz satellite (still tracked with a
    # 15 Hz PLL) reads ~23.5 on synthesized recordings, and after bit sync the phase-lock test
    # below catches a lost carrier whatever the C/N0 estimate says
    cn0_lock_min_dbhz: float = Field(21.0, ge=0.0, le=60.0)
    # after bit sync, cos(2Δφ) (NBD/NBP of bit-aligned 20-ms sums over the 1-s history) below this
    # for lost_lock_s → loss. Noise alone reads 0 ± 0.14, a 25 dB-Hz satellite 0.6–0.8
    pll_lock_min: float = Field(0.4, ge=-1.0, le=1.0)
    lost_lock_s: float = Field(0.5, gt=0.0)
    nwpr_m: int = Field(20, ge=2, le=100)  # NWPR epochs per block


class PvtConfig(BaseModel):
    """Weighted least squares PVT (receiver/pvt.py)."""

    model_config = _FROZEN
    elevation_mask_deg: float = Field(10.0, ge=-90.0, le=90.0)
    cn0_mask_dbhz: float = Field(25.0, ge=0.0, le=60.0)
    # σ² = a + b·10^(−C/N0/10)  [m²], C/N0 in dB-Hz (the thesis' variance model). Defaults: a = (0.5 m)²,
    # b chosen so that 40 dB-Hz gives about 1.7 m σ; "heavy" degradation multiplies b (see docs/receiver.md).
    sigma2_a_m2: float = Field(0.25, ge=0.0)
    sigma2_b_m2hz: float = Field(3.0e4, ge=0.0)
    raim: bool = True
    raim_pfa: float = Field(1e-3, gt=0.0, lt=1.0)
    iono_model: Literal["klobuchar", "off"] = "klobuchar"
    trop_model: Literal["saastamoinen", "off"] = "saastamoinen"
    min_sats: int = Field(4, ge=4, le=32)
    max_gdop: float = Field(20.0, gt=0.0)
    rate_hz: float = Field(1.0, ge=1.0, le=50.0)  # observable / fix output rate
    carrier_smoothing_s: float = Field(100.0, ge=0.0, le=600.0)  # Hatch filter window for PVT (0: off)


class ReceiverConfig(BaseModel):
    """Everything the scalar receiver needs."""

    model_config = _FROZEN
    n_channels: int = Field(8, ge=1, le=32)
    # tracking threads: the kernel releases the GIL, so channel groups can run concurrently. 1 by
    # default (campaigns scale out with one process per scenario); 2 on a dedicated 2-core machine.
    threads: int = Field(1, ge=1, le=16)
    prns: tuple[int, ...] = tuple(range(1, 33))
    start: Literal["cold", "warm", "hot"] = "cold"
    # hot start: approximate receiver position (ECEF m); None → no position prior (cold/warm)
    approx_ecef_m: tuple[float, float, float] | None = None
    acquisition: AcquisitionConfig = AcquisitionConfig()
    tracking: TrackingConfig = TrackingConfig()
    pvt: PvtConfig = PvtConfig()
    # settings of the navigation filter of the fusion modes (receiver.fusion.tc_config.TcConfig fields),
    # validated when a tc/tc-ms receiver is built
    fusion: dict[str, Any] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _check_prns(self) -> ReceiverConfig:
        bad = [p for p in self.prns if not 1 <= p <= 32]
        if bad or not self.prns:
            raise ValueError(f"prns must be a non-empty list of GPS PRNs 1..32, got {list(self.prns)}")
        return self

    @classmethod
    def from_dict(cls, data: dict) -> ReceiverConfig:
        """Validate a mapping; errors name the offending field."""
        try:
            return cls.model_validate(data)
        except ValidationError as exc:
            raise ConfigError(_describe(exc)) from None

    def with_updates(self, **fields) -> ReceiverConfig:
        """A copy with some top-level fields replaced (validated)."""
        return ReceiverConfig.from_dict({**self.model_dump(), **fields})


def _describe(exc: ValidationError) -> str:
    parts = []
    for err in exc.errors():
        loc = ".".join(str(x) for x in err["loc"]) or "receiver config"
        parts.append(f"{loc}: {err['msg']} (got {err.get('input')!r})")
    return "invalid receiver configuration: " + "; ".join(parts)


def load_receiver_config(path: str | Path) -> ReceiverConfig:
    """Read a YAML receiver configuration file (fields as in ``ReceiverConfig``)."""
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: a receiver configuration must be a mapping of fields")
    return ReceiverConfig.from_dict(data)
