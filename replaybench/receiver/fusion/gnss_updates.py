"""GNSS measurement models of the tightly coupled filter: pseudorange and pseudorange rate.

Per satellite (IS-GPS-200 §20.3.3.3.3.1 clock, §20.3.3.4.3 orbit and Earth rotation):

    ρ̂  = |R(ω_e τ) r_s(t_tx) − r_a| + b_sys − c Δt_sv + I + T
    ρ̇̂  = u · (R(ω_e τ) v_s − v_a) + d − c Δṫ_sv,          u = (R r_s − r_a) / |R r_s − r_a|

with t_tx = t_sv − Δt_sv, t_sv = t_rx − ρ/c (the receiver clock cancels; spp.sat_states_at_tx),
the antenna r_a = r + C_b_e l_b (lever arm l_b in the body frame) and v_a = v, Klobuchar
ionosphere I (§20.3.3.5.2.5) and Saastamoinen troposphere T (gnss.atmosphere). With the
error convention of ``error_model`` (truth − estimate) the rows of H are

    pseudorange:  ∂/∂δr = −uᵀ,  ∂/∂ψ = uᵀ[(C l_b)×],  ∂/∂δb_sys = 1
    rate:         ∂/∂δv = −uᵀ,  ∂/∂δd = 1

Variances follow the thesis' C/N0 model σ² = a + b·10^(−C/N0/10) (``receiver.pvt``); a
satellite is excluded below the elevation mask (10°) or the C/N0 mask (38 dB-Hz for TC).

Satellite numbering: ``Observation.prn`` 1..32 is GPS; ``GALILEO_PRN_OFFSET + n`` is Galileo
En (there is no system field in the record); Galileo rows observe the Galileo clock state."""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from replaybench.core.constants import C_MPS, F_L1_HZ, OMEGA_E_DOT_RADPS
from replaybench.core.errors import NotFoundError
from replaybench.core.frames import ecef_to_geodetic, rot_ecef_to_enu
from replaybench.core.records import Observation
from replaybench.gnss.atmosphere import klobuchar_delay_m, saastamoinen_delay_m
from replaybench.gnss.navdata import NavData
from replaybench.gnss.orbit import sat_clock, sat_pos_vel
from replaybench.receiver.config import PvtConfig
from replaybench.receiver.fusion.error_model import ATT, CLK_GAL, CLK_GPS, DRIFT, N_STATES, POS, VEL, skew3
from replaybench.receiver.fusion.ins import InsState
from replaybench.receiver.pvt import pseudorange_sigma2_m2

__all__ = [
    "GALILEO_PRN_OFFSET",
    "LAMBDA_L1_M",
    "GnssMeasurementConfig",
    "ClockState",
    "SatelliteSource",
    "SatPrediction",
    "MeasurementBlock",
    "cn0_variance",
    "antenna_state",
    "predict_satellites",
    "measurement_rows",
    "gnss_measurements",
    "stack_blocks",
]

_LOG = logging.getLogger(__name__)
GALILEO_PRN_OFFSET = 100  # Observation.prn = 100 + n for Galileo En
LAMBDA_L1_M = C_MPS / F_L1_HZ  # L1/E1 carrier wavelength [m]
_EPH_REFRESH_S = 600.0  # re-select a satellite's ephemeris after this long [s]
_SITE_REUSE_M = 10.0  # reuse the receiver's geodetic conversion within this distance [m]
_ORBIT_SPAN_S = 1.0  # exact orbit evaluation at least this often per satellite [s]
_ORBIT_DIFF_S = 0.01  # step for the acceleration by differencing the analytic velocity [s]


class GnssMeasurementConfig(BaseModel):
    """Masks and noise of the GNSS updates (TC and vector tracking)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    elevation_mask_deg: float = Field(10.0, ge=-90.0, le=90.0)
    cn0_mask_dbhz: float = Field(38.0, ge=0.0, le=60.0)
    pr_sigma2_a_m2: float = Field(0.25, ge=0.0)  # σ²_ρ = a + b·10^(−C/N0/10)
    pr_sigma2_b_m2hz: float = Field(3.0e4, ge=0.0)
    prr_sigma2_a_m2ps2: float = Field(0.0025, ge=0.0)  # σ²_ρ̇ = a + b·10^(−C/N0/10)
    prr_sigma2_b_m2hzps2: float = Field(300.0, ge=0.0)
    use_pseudorange_rate: bool = True
    iono_model: str = Field("klobuchar", pattern="^(klobuchar|off)$")
    trop_model: str = Field("saastamoinen", pattern="^(saastamoinen|off)$")
    lever_arm_b_m: tuple[float, float, float] = (0.0, 0.0, 0.0)  # IMU → antenna, body frame


def cn0_variance(cn0_dbhz, a: float, b: float) -> np.ndarray:
    """σ² = a + b·10^(−C/N0/10), the thesis' C/N0-dependent variance model (any unit of a, b)."""
    return a + b * 10.0 ** (-np.asarray(cn0_dbhz, dtype=float) / 10.0)


@dataclass(slots=True)
class ClockState:
    """Receiver clock estimates ×c: bias against GPS and Galileo time [m], drift [m/s]."""

    bias_gps_m: float = 0.0
    bias_gal_m: float = 0.0
    drift_mps: float = 0.0

    def bias_m(self, prn: int) -> float:
        return self.bias_gal_m if prn > GALILEO_PRN_OFFSET else self.bias_gps_m


@dataclass(slots=True)
class SatelliteSource:
    """Ephemeris lookup (NavData, or a mapping PRN → ephemeris such as what a cold-started
    receiver has decoded so far, optionally with an ``iono`` attribute) with a per-PRN cache;
    with a mapping, a PRN without an ephemeris is looked up again at the next call (it may be decoded
    by then)."""

    nav: NavData | Mapping
    _cache: dict = field(default_factory=dict)
    _orbit: dict = field(default_factory=dict)
    _site: tuple | None = None  # (pos, lat_deg, lon_deg, h_m, R_enu) of the last geodetic conversion

    def ephemeris(self, prn: int, t_gps_s: float):
        """The ephemeris for ``prn`` at ``t_gps_s``, or None when there is none."""
        hit = self._cache.get(prn)
        # a NavData miss is final; a decoded-so-far mapping may have the ephemeris by the next call
        final = hit is not None and (hit[0] is not None or isinstance(self.nav, NavData))
        if final and abs(t_gps_s - hit[1]) < _EPH_REFRESH_S:
            return hit[0]
        eph = None
        if isinstance(self.nav, NavData):
            system, n = ("E", prn - GALILEO_PRN_OFFSET) if prn > GALILEO_PRN_OFFSET else ("G", prn)
            try:
                eph = self.nav.select(n, t_gps_s, system)
            except NotFoundError as exc:
                _LOG.debug("PRN %d: %s", prn, exc)
        else:
            eph = self.nav.get(prn)
        self._cache[prn] = (eph, t_gps_s)
        return eph

    def orbit(self, eph, prn: int, t_gps_s: float) -> tuple[np.ndarray, np.ndarray, float, float]:
        """(position [m], velocity [m/s], clock [s], clock drift [s/s]) of the SV at GPS time t.

        Evaluated exactly (gnss.orbit, IS-GPS-200 Table 20-IV and §20.3.3.3.3.1) once per
        ``_ORBIT_SPAN_S`` and by a second-order Taylor expansion in between: the neglected jerk
        term is ~1e-5 m over ±0.5 s for a MEO orbit, far below any pseudorange noise."""
        hit = self._orbit.get(prn)
        if hit is None or hit[0] is not eph or abs(t_gps_s - hit[1]) > 0.5 * _ORBIT_SPAN_S:
            t1 = t_gps_s + _ORBIT_DIFF_S
            pos, vel = sat_pos_vel(eph, t_gps_s)
            _, vel1 = sat_pos_vel(eph, t1)
            clk, drift = sat_clock(eph, t_gps_s)
            _, drift1 = sat_clock(eph, t1)
            h = t1 - t_gps_s  # the representable step (GPS seconds resolve to 2.4e-7 s)
            hit = (
                eph,
                t_gps_s,
                np.asarray(pos, float),
                np.asarray(vel, float),
                (np.asarray(vel1) - vel) / h,
                float(clk),
                float(drift),
                float(drift1 - drift) / h,
            )
            self._orbit[prn] = hit
        _, t0, p, v, a, c, d, dd = hit
        dt = t_gps_s - t0
        return p + (v + 0.5 * a * dt) * dt, v + a * dt, c + (d + 0.5 * dd * dt) * dt, d + dd * dt

    def iono(self):
        """(alpha, beta) Klobuchar coefficients of the nav data, or None."""
        if (
            isinstance(self.nav, NavData)
            and self.nav.iono_alpha is not None
            and self.nav.iono_beta is not None
        ):
            return self.nav.iono_alpha, self.nav.iono_beta
        return None if isinstance(self.nav, NavData) else getattr(self.nav, "iono", None)


@dataclass(slots=True)
class SatPrediction:
    """Predicted observables of one satellite at one receive time."""

    prn: int
    pseudorange_m: float  # including receiver clock bias
    rate_mps: float  # including receiver clock drift
    los_e: np.ndarray  # (3,) unit vector receiver → satellite
    elevation_deg: float


@dataclass(slots=True)
class _Site:
    """Receiver geometry shared by every satellite of an epoch."""

    pos_m: np.ndarray
    vel_mps: np.ndarray
    up_e: np.ndarray
    lat_rad: float
    lon_rad: float
    h_m: float
    enu: np.ndarray


def _site(pos_m: np.ndarray, vel_mps: np.ndarray, source: SatelliteSource | None = None) -> _Site:
    """Receiver geometry; the geodetic conversion is reused while the receiver stays within
    ``_SITE_REUSE_M`` of the last one (atmosphere and elevation change negligibly)."""
    hit = None if source is None else source._site
    if hit is not None and float(np.sum((hit[0] - pos_m) ** 2)) < _SITE_REUSE_M**2:
        _, lat, lon, h, r = hit
    else:
        lat, lon, h = (float(x) for x in ecef_to_geodetic(pos_m))
        r = rot_ecef_to_enu(lat, lon)
        if source is not None:
            source._site = (pos_m.copy(), lat, lon, h, r)
    return _Site(pos_m, vel_mps, r[2], math.radians(lat), math.radians(lon), h, r)


def antenna_state(ins: InsState, lever_arm_b_m, t_rx_gps_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Antenna position and velocity at ``t_rx_gps_s``, extrapolated from the INS state time."""
    lever = ins.C_b_e @ np.asarray(lever_arm_b_m, dtype=float)
    return ins.pos_ecef_m + lever + ins.vel_ecef_mps * (t_rx_gps_s - ins.t_gps_s), ins.vel_ecef_mps


def _add_atmosphere(
    preds: list[SatPrediction], site: _Site, t_rx_gps_s: float, iono, cfg: GnssMeasurementConfig
) -> None:
    """Add Klobuchar + Saastamoinen delays to the predicted pseudoranges, all satellites at once."""
    if not preds:
        return
    los = np.array([p.los_e for p in preds])
    el = np.radians([p.elevation_deg for p in preds])
    corr = np.zeros(len(preds))
    if cfg.iono_model == "klobuchar" and iono is not None:
        enu = los @ site.enu.T
        az = np.mod(np.arctan2(enu[:, 0], enu[:, 1]), 2 * np.pi)
        corr += klobuchar_delay_m(iono[0], iono[1], site.lat_rad, site.lon_rad, az, el, t_rx_gps_s)
    if cfg.trop_model == "saastamoinen":
        corr += np.where(el > 0.0, saastamoinen_delay_m(site.lat_rad, site.h_m, np.maximum(el, 1e-3)), 0.0)
    for p, c in zip(preds, corr, strict=True):
        p.pseudorange_m += float(c)


def _rot_z(v: np.ndarray, angle_rad: float) -> np.ndarray:
    """Sagnac rotation of one vector (the scalar fast path of gnss.orbit.sagnac_rotate)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]])


def _geometry(
    source: SatelliteSource, eph, prn: int, t_sv_s: float, site: _Site, clocks: ClockState
) -> SatPrediction:
    """Prediction without atmosphere for SV clock time of transmission ``t_sv_s``. The SV clock is
    taken at t_sv (it changes by < 1e-13 s over the Δt_sv ≈ 1 ms to t_tx)."""
    _, _, clk, drift = source.orbit(eph, prn, t_sv_s)
    pos, vel, _, _ = source.orbit(eph, prn, t_sv_s - clk)
    d0 = pos - site.pos_m
    th = OMEGA_E_DOT_RADPS * math.sqrt(float(d0 @ d0)) / C_MPS
    pos_r, vel_r = _rot_z(pos, th), _rot_z(vel, th)
    d = pos_r - site.pos_m
    rng = math.sqrt(float(d @ d))
    u = d / rng
    el = math.asin(max(-1.0, min(1.0, float(u @ site.up_e))))
    pr = rng + clocks.bias_m(prn) - C_MPS * clk
    rate = float(u @ (vel_r - site.vel_mps)) + clocks.drift_mps - C_MPS * drift
    return SatPrediction(prn, pr, rate, u, math.degrees(el))


def _geometry_at(
    source: SatelliteSource, prn: int, t_rx_gps_s: float, site: _Site, clocks: ClockState, pr_m: float | None
) -> SatPrediction | None:
    eph = source.ephemeris(prn, t_rx_gps_s)
    if eph is None:
        return None
    if pr_m is not None:
        return _geometry(source, eph, prn, t_rx_gps_s - pr_m / C_MPS, site, clocks)
    pred = _geometry(source, eph, prn, t_rx_gps_s - 0.075, site, clocks)
    for _ in range(2):
        pred = _geometry(source, eph, prn, t_rx_gps_s - pred.pseudorange_m / C_MPS, site, clocks)
    return pred


def predict_satellites(
    source: SatelliteSource,
    prns,
    t_rx_gps_s: float,
    pos_m: np.ndarray,
    vel_mps: np.ndarray,
    clocks: ClockState,
    cfg: GnssMeasurementConfig,
    pr_m: dict[int, float] | None = None,
) -> dict[int, SatPrediction]:
    """Predicted pseudorange and rate of each PRN at receiver time ``t_rx_gps_s`` for an antenna at
    ``pos_m`` moving at ``vel_mps``. The transmit time comes from the measured pseudorange
    ``pr_m[prn]`` when given, else from the predicted geometry (light-time iterations). PRNs
    without ephemeris are left out."""
    site = _site(np.asarray(pos_m, float), np.asarray(vel_mps, float), source)
    preds = [
        p
        for prn in prns
        if (p := _geometry_at(source, prn, t_rx_gps_s, site, clocks, (pr_m or {}).get(prn))) is not None
    ]
    _add_atmosphere(preds, site, t_rx_gps_s, source.iono(), cfg)
    return {p.prn: p for p in preds}


@dataclass(slots=True)
class MeasurementBlock:
    """Stacked measurement rows: innovations ν (m,), H (m, 18), variances (m,), labels."""

    innovation: np.ndarray
    H: np.ndarray
    r_var: np.ndarray
    prns: list[int]
    kinds: list[str]  # "pr" or "prr" per row
    excluded: dict[int, str] = field(default_factory=dict)  # prn → reason

    @property
    def size(self) -> int:
        return int(self.innovation.size)


def measurement_rows(
    pred: SatPrediction, ins: InsState, cfg: GnssMeasurementConfig
) -> tuple[np.ndarray, np.ndarray]:
    """H rows (2, 18) of the pseudorange and pseudorange rate of one satellite (module docstring)."""
    h = np.zeros((2, N_STATES))
    u = pred.los_e
    h[0, POS] = -u
    h[0, ATT] = u @ skew3(ins.C_b_e @ np.asarray(cfg.lever_arm_b_m, dtype=float))
    h[0, CLK_GAL if pred.prn > GALILEO_PRN_OFFSET else CLK_GPS] = 1.0
    h[1, VEL] = -u
    h[1, DRIFT] = 1.0
    return h[0], h[1]


def stack_blocks(blocks: Sequence[MeasurementBlock]) -> MeasurementBlock:
    """One block with the rows of all ``blocks`` in order (labels and exclusions kept)."""
    if len(blocks) == 1:
        return blocks[0]
    if not blocks:
        return MeasurementBlock(np.zeros(0), np.zeros((0, N_STATES)), np.zeros(0), [], [])
    excluded = {k: v for b in blocks for k, v in b.excluded.items()}
    return MeasurementBlock(
        np.concatenate([b.innovation for b in blocks]),
        np.vstack([b.H for b in blocks]),
        np.concatenate([b.r_var for b in blocks]),
        [p for b in blocks for p in b.prns],
        [k for b in blocks for k in b.kinds],
        excluded,
    )


def _usable(o: Observation, cfg: GnssMeasurementConfig) -> str:
    if not (np.isfinite(o.pseudorange_m) and np.isfinite(o.cn0_dbhz)):
        return "not finite"
    if o.cn0_dbhz < cfg.cn0_mask_dbhz:
        return f"C/N0 {o.cn0_dbhz:.1f} < {cfg.cn0_mask_dbhz:g} dB-Hz"
    return ""


def gnss_measurements(
    obs: Sequence[Observation],
    ins: InsState,
    clocks: ClockState,
    source: SatelliteSource,
    cfg: GnssMeasurementConfig,
    t_rx_gps_s: float,
) -> MeasurementBlock:
    """Innovations and H rows of every usable satellite of one epoch (module docstring)."""
    excl = {}
    use = []
    for o in obs:
        why = _usable(o, cfg)
        if why:
            excl[o.prn] = why
        else:
            use.append(o)
    pos_a, vel_a = antenna_state(ins, cfg.lever_arm_b_m, t_rx_gps_s)
    preds = predict_satellites(
        source,
        [o.prn for o in use],
        t_rx_gps_s,
        pos_a,
        vel_a,
        clocks,
        cfg,
        {o.prn: o.pseudorange_m for o in use},
    )
    nu, rows, var, prns, kinds = [], [], [], [], []
    pr_cfg = PvtConfig(sigma2_a_m2=cfg.pr_sigma2_a_m2, sigma2_b_m2hz=cfg.pr_sigma2_b_m2hz)
    for o in use:
        pred = preds.get(o.prn)
        if pred is None:
            excl[o.prn] = "no ephemeris"
            continue
        if pred.elevation_deg < cfg.elevation_mask_deg:
            excl[o.prn] = f"elevation {pred.elevation_deg:.1f} < {cfg.elevation_mask_deg:g} deg"
            continue
        h_pr, h_prr = measurement_rows(pred, ins, cfg)
        nu.append(o.pseudorange_m - pred.pseudorange_m)
        rows.append(h_pr)
        var.append(float(pseudorange_sigma2_m2(o.cn0_dbhz, pr_cfg)))
        prns.append(o.prn)
        kinds.append("pr")
        if cfg.use_pseudorange_rate and np.isfinite(o.doppler_hz):
            nu.append(-LAMBDA_L1_M * o.doppler_hz - pred.rate_mps)
            rows.append(h_prr)
            var.append(float(cn0_variance(o.cn0_dbhz, cfg.prr_sigma2_a_m2ps2, cfg.prr_sigma2_b_m2hzps2)))
            prns.append(o.prn)
            kinds.append("prr")
    H = np.array(rows) if rows else np.zeros((0, N_STATES))
    return MeasurementBlock(np.array(nu, dtype=float), H, np.array(var, dtype=float), prns, kinds, excl)
