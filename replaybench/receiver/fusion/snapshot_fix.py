"""Snapshot fix of one epoch for the fusion navigators before their filter starts: the
C/N0-weighted SPP position and clock (``gnss.spp``) and, at that position, the velocity and clock
drift from the pseudorange rates by least squares (the prediction model of ``gnss_updates``
without atmosphere, which does not change the range rate)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from replaybench.core.records import Fix, Observation
from replaybench.gnss.navdata import NavData
from replaybench.gnss.spp import InsufficientSatellitesError, solve_spp
from replaybench.receiver.config import PvtConfig
from replaybench.receiver.fusion.gnss_updates import (
    LAMBDA_L1_M,
    ClockState,
    GnssMeasurementConfig,
    SatelliteSource,
    predict_satellites,
)
from replaybench.receiver.pvt import pseudorange_sigma2_m2

__all__ = ["spp_fix"]

_NO_ATMOSPHERE = GnssMeasurementConfig(iono_model="off", trop_model="off")


def spp_fix(
    obs: Sequence[Observation],
    t_rx_gps_s: float,
    source: SatelliteSource,
    cfg: PvtConfig,
    x0_ecef_m: np.ndarray | None = None,
) -> Fix:
    """Snapshot WLS fix (gnss.spp) from one epoch, C/N0-weighted, with the velocity and clock drift
    from the pseudorange rates by least squares at the SPP position. Masks and validity follow
    ``cfg`` (C/N0, elevation, min_sats, max_gdop); used to initialise the filters."""
    use = [
        o
        for o in obs
        if np.isfinite(o.pseudorange_m)
        and np.isfinite(o.cn0_dbhz)
        and o.cn0_dbhz >= cfg.cn0_mask_dbhz
        and o.prn <= 32
        and source.ephemeris(o.prn, t_rx_gps_s) is not None
    ]
    nan3 = np.full(3, np.nan)
    invalid = Fix(t_rx_gps_s, nan3, nan3.copy(), float("nan"), float("nan"), len(use), False)
    if len(use) < cfg.min_sats:
        return invalid
    nav = (
        source.nav
        if isinstance(source.nav, NavData)
        else {o.prn: source.ephemeris(o.prn, t_rx_gps_s) for o in use}
    )
    iono = cfg.iono_model == "klobuchar" and source.iono() is not None
    w = 1.0 / pseudorange_sigma2_m2([o.cn0_dbhz for o in use], cfg)
    try:
        sol = solve_spp(
            [o.pseudorange_m for o in use],
            [o.prn for o in use],
            t_rx_gps_s,
            nav,
            x0=x0_ecef_m,
            iono=iono,
            tropo=cfg.trop_model == "saastamoinen",
            weights=w,
            elev_mask_deg=cfg.elevation_mask_deg,
        )
    except (InsufficientSatellitesError, np.linalg.LinAlgError):
        return invalid
    if not (
        sol.converged
        and len(sol.prns) >= cfg.min_sats
        and sol.dops.pdop < cfg.max_gdop
        and 6.0e6 < np.linalg.norm(sol.ecef_m) < 7.0e6
    ):
        return invalid
    vel, drift = _velocity_lsq([o for o in use if o.prn in sol.prns], t_rx_gps_s, source, sol.ecef_m, cfg)
    return Fix(
        t_rx_gps_s,
        sol.ecef_m.copy(),
        vel,
        sol.clock_bias_m,
        drift,
        len(sol.prns),
        True,
        sol.dops.pdop,
        sol.dops.hdop,
        sol.dops.vdop,
        tuple(sol.prns),
    )


def _velocity_lsq(
    obs: Sequence[Observation], t: float, source: SatelliteSource, pos_m: np.ndarray, cfg: PvtConfig
) -> tuple[np.ndarray, float]:
    """ρ̇ = −λ f_D = u·(v_s − v) + d − c Δṫ_sv solved for (v, d) with C/N0 weights."""
    meas = {o.prn: o for o in obs if np.isfinite(o.doppler_hz)}
    preds = predict_satellites(
        source,
        list(meas),
        t,
        pos_m,
        np.zeros(3),
        ClockState(),
        _NO_ATMOSPHERE,
        {p: o.pseudorange_m for p, o in meas.items()},
    )
    if len(preds) < 4:
        return np.full(3, np.nan), float("nan")
    H = np.array([np.r_[-preds[p].los_e, 1.0] for p in preds])
    y = np.array([-LAMBDA_L1_M * meas[p].doppler_hz - preds[p].rate_mps for p in preds])
    w = 1.0 / pseudorange_sigma2_m2([meas[p].cn0_dbhz for p in preds], cfg)
    sol = np.linalg.lstsq(H * np.sqrt(w)[:, None], y * np.sqrt(w), rcond=None)[0]
    return sol[:3], float(sol[3])
