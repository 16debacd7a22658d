"""Position-error statistics of one run against its reference (REFERENCE.md, positioning metrics).

Percentiles use numpy's "linear" definition (method="linear"); the output says so."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from replaybench.core.errors import ConfigError
from replaybench.core.frames import ecef_to_geodetic
from replaybench.scoring.align import interpolate_reference
from replaybench.scoring.enu_errors import rotate_to_enu
from replaybench.scoring.series import FixSeries, ReferenceSeries, clean_fixes

__all__ = ["ScoreConfig", "Metrics", "ScoredEpochs", "score", "service_class", "SERVICE_CLASS_LIMITS_M",
           "PERCENTILE_METHOD"]

PERCENTILE_METHOD = "linear"
# road-ITS reference classes at 95 % (REFERENCE.md): class k when HPE95 <= limit
SERVICE_CLASS_LIMITS_M = (0.1, 1.0, 5.0, 25.0)


@dataclass(frozen=True, slots=True)
class ScoreConfig:
    """How a run is scored. Times are absolute GPS seconds since the GPS epoch."""

    rate_hz: float | None = None  # receiver output rate; None = inferred from the fix epochs
    window_s: tuple[float, float] | None = None  # [start, end) scored interval
    t_start_gps_s: float | None = None  # start of the run (TTFF origin); default: window start
    tolerance_s: float = 0.06  # max distance to the nearest reference sample
    ref_max_gap_s: float = 1.0  # bracketing reference samples further apart than this: not scored
    gap_threshold_s: float | None = None  # continuity gap; None = 1.5 output periods

    def __post_init__(self) -> None:
        if self.rate_hz is not None and not self.rate_hz > 0:
            raise ConfigError(f"rate_hz must be > 0, got {self.rate_hz}")
        if self.window_s is not None and not self.window_s[1] > self.window_s[0]:
            raise ConfigError(f"window_s end must be after start, got {list(self.window_s)}")
        if not self.tolerance_s >= 0:
            raise ConfigError(f"tolerance_s must be >= 0, got {self.tolerance_s}")


@dataclass(slots=True)
class ScoredEpochs:
    """Per-epoch results behind the metrics (for plots): scored epochs only."""

    t_gps_s: np.ndarray
    enu_err_m: np.ndarray  # (n, 3)
    hpe_m: np.ndarray
    vel_enu_err_mps: np.ndarray  # (n, 3)
    ref_ecef_m: np.ndarray
    est_ecef_m: np.ndarray


@dataclass(slots=True)
class Metrics:
    """The metrics of one run. ``None`` where a statistic has no data (never NaN)."""

    n_epochs: int
    n_valid: int
    n_scored: int
    n_unmatched: int
    n_duplicates: int
    n_expected: int
    rate_hz: float | None
    window_s: list[float] | None
    hpe_mean_m: float | None
    hpe_max_m: float | None
    hpe_p50_m: float | None
    hpe_p75_m: float | None
    hpe_p95_m: float | None
    hpe_rms_m: float | None
    vpe_p95_m: float | None
    vpe_mean_abs_m: float | None
    err3d_p95_m: float | None
    err3d_mean_m: float | None
    vel_rms_e_mps: float | None
    vel_rms_n_mps: float | None
    vel_rms_u_mps: float | None
    availability_pct: float
    availability_after_first_fix_pct: float | None
    ttff_s: float | None
    n_gaps: int
    max_gap_s: float | None
    service_class: int | None  # 1..4, None when HPE95 > 25 m or no fix
    percentile_method: str = PERCENTILE_METHOD
    messages: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return asdict(self)


def service_class(hpe_p95_m: float | None) -> int | None:
    """Road-ITS class at 95 %: 1 (≤ 0.1 m), 2 (≤ 1 m), 3 (≤ 5 m), 4 (≤ 25 m), else None."""
    if hpe_p95_m is None:
        return None
    for k, limit in enumerate(SERVICE_CLASS_LIMITS_M, start=1):
        if hpe_p95_m <= limit:
            return k
    return None


def _f(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _pct(values: np.ndarray, q: float) -> float | None:
    return _f(np.percentile(values, q, method=PERCENTILE_METHOD)) if values.size else None


def _infer_rate_hz(t: np.ndarray) -> float | None:
    if t.size < 2:
        return None
    dt = float(np.median(np.diff(t)))
    return 1.0 / dt if dt > 0 else None


def _window(fixes: FixSeries, cfg: ScoreConfig, rate_hz: float | None) -> tuple[float, float] | None:
    if cfg.window_s is not None:
        return float(cfg.window_s[0]), float(cfg.window_s[1])
    if len(fixes) == 0:
        return None
    period = 1.0 / rate_hz if rate_hz else 0.0
    start = cfg.t_start_gps_s if cfg.t_start_gps_s is not None else float(fixes.t_gps_s[0])
    return start, float(fixes.t_gps_s[-1]) + period


def _expected(window: tuple[float, float] | None, rate_hz: float | None) -> int:
    if window is None or not rate_hz:
        return 0
    return int(math.floor((window[1] - window[0]) * rate_hz + 1e-6))


def _gaps(t_valid: np.ndarray, window, threshold_s: float) -> tuple[int, float | None]:
    if window is None:
        return 0, None
    edges = np.concatenate([[window[0]], t_valid, [window[1]]]) if t_valid.size else np.array(window)
    d = np.diff(edges)
    if t_valid.size:
        d[0] = 0.0  # before the first fix is TTFF, not a continuity gap
    big = d[d > threshold_s]
    return int(big.size), _f(d.max()) if d.size else None


def score(fixes: FixSeries, ref: ReferenceSeries, cfg: ScoreConfig | None = None
          ) -> tuple[Metrics, ScoredEpochs]:
    """Score a run: align, compute ENU errors and every statistic of :class:`Metrics`."""
    cfg = cfg or ScoreConfig()
    messages: list[str] = []
    n_raw = len(fixes)
    fixes, n_dup = clean_fixes(fixes)
    if n_dup:
        messages.append(f"{n_dup} duplicated epochs dropped")
    rate = cfg.rate_hz or _infer_rate_hz(fixes.t_gps_s)
    window = _window(fixes, cfg, rate)
    in_win = (np.ones(len(fixes), bool) if window is None
              else (fixes.t_gps_s >= window[0] - 1e-9) & (fixes.t_gps_s < window[1] - 1e-9))
    t = fixes.t_gps_s[in_win]
    valid = fixes.valid[in_win]
    ref_pos, ref_vel, matched = interpolate_reference(ref, t, cfg.tolerance_s, cfg.ref_max_gap_s)
    use = valid & matched
    n_unmatched = int(np.count_nonzero(valid & ~matched))
    if n_unmatched:
        messages.append(f"{n_unmatched} valid epochs have no reference within {cfg.tolerance_s} s "
                        "and are not scored")
    est = fixes.ecef_m[in_win][use]
    ref_geo = ecef_to_geodetic(ref_pos[use]) if est.size else np.zeros((0, 3))
    err = rotate_to_enu(est - ref_pos[use], ref_geo[:, 0], ref_geo[:, 1])
    vel_err = rotate_to_enu(fixes.vel_ecef_mps[in_win][use] - ref_vel[use], ref_geo[:, 0], ref_geo[:, 1])
    hpe = np.hypot(err[:, 0], err[:, 1])
    e3d = np.linalg.norm(err, axis=1)
    n_expected = _expected(window, rate)
    n_valid = int(np.count_nonzero(valid))
    if n_valid == 0:
        messages.append("no valid fix in the scored window")
    t_start = cfg.t_start_gps_s if cfg.t_start_gps_s is not None else (window[0] if window else None)
    t_valid = t[valid]
    # TTFF is a property of the whole run, not of the scored window
    t_valid_all = fixes.t_gps_s[fixes.valid]
    if t_start is not None:
        t_valid_all = t_valid_all[t_valid_all >= t_start - 1e-9]
    ttff = _f(t_valid_all[0] - t_start) if t_valid_all.size and t_start is not None else None
    after_first = None
    if t_valid.size and rate and window:
        n_after = int(math.floor((window[1] - t_valid[0]) * rate + 1e-6))
        after_first = _f(100.0 * min(n_valid, n_after) / n_after) if n_after else None
    threshold = cfg.gap_threshold_s or (1.5 / rate if rate else 1.5)
    n_gaps, max_gap = _gaps(t_valid, window, threshold)
    vel_ok = np.all(np.isfinite(vel_err), axis=1)

    def vel_rms(axis: int) -> float | None:
        v = vel_err[vel_ok, axis]
        return _f(np.sqrt(np.mean(v**2))) if v.size else None

    p95 = _pct(hpe, 95)
    metrics = Metrics(
        n_epochs=n_raw, n_valid=n_valid, n_scored=int(hpe.size), n_unmatched=n_unmatched,
        n_duplicates=n_dup, n_expected=n_expected, rate_hz=_f(rate) if rate else None,
        window_s=list(window) if window else None,
        hpe_mean_m=_f(hpe.mean()) if hpe.size else None, hpe_max_m=_f(hpe.max()) if hpe.size else None,
        hpe_p50_m=_pct(hpe, 50), hpe_p75_m=_pct(hpe, 75), hpe_p95_m=p95,
        hpe_rms_m=_f(np.sqrt(np.mean(hpe**2))) if hpe.size else None,
        vpe_p95_m=_pct(np.abs(err[:, 2]), 95),
        vpe_mean_abs_m=_f(np.abs(err[:, 2]).mean()) if hpe.size else None,
        err3d_p95_m=_pct(e3d, 95), err3d_mean_m=_f(e3d.mean()) if hpe.size else None,
        vel_rms_e_mps=vel_rms(0), vel_rms_n_mps=vel_rms(1), vel_rms_u_mps=vel_rms(2),
        availability_pct=_f(100.0 * min(n_valid, n_expected) / n_expected) if n_expected else 0.0,
        availability_after_first_fix_pct=after_first, ttff_s=ttff, n_gaps=n_gaps, max_gap_s=max_gap,
        service_class=service_class(p95), messages=messages,
    )
    epochs = ScoredEpochs(t[use], err, hpe, vel_err, ref_pos[use], est)
    return metrics, epochs
