"""The tightly coupled navigators' output: fix validity and the ``Fix`` of a filter solution.

A solution is a positioning fix while its horizontal 1σ is within ``valid_sigma_h_m`` and it is not
free inertial: a GNSS row was accepted within ``max_inertial_coast_s`` or (multi-sensor modes) an
odometer / ZUPT / visual-translation row within ``max_aiding_age_s`` (docs/fusion.md, "Fix
validity"). The DOPs are those of the pseudorange rows the update accepted."""

from __future__ import annotations

import numpy as np

from replaybench.core.records import Fix
from replaybench.receiver.fusion.error_model import POS
from replaybench.receiver.fusion.gnss_updates import ClockState, MeasurementBlock
from replaybench.receiver.fusion.ins import InsState
from replaybench.receiver.fusion.tc_config import TcConfig

__all__ = ["fix_validity", "horizontal_sigma_m", "solution_fix"]

_TOL_S = 1e-6  # time-stamp tolerance [s]


def fix_validity(
    cfg: TcConfig,
    multisensor: bool,
    t_gps_s: float,
    t_last_gnss_s: float,
    t_last_aiding_s: float,
    sigma_h_m: float,
) -> tuple[bool, str]:
    """(valid, reason if not) of the solution at ``t_gps_s`` with horizontal σ ``sigma_h_m``, given
    the state times of the last accepted GNSS row and of the last accepted speed-observing aiding
    row (``-inf`` when there was none; aiding counts only when ``multisensor``)."""
    why = []
    gnss_age_s = t_gps_s - t_last_gnss_s
    aid_age_s = t_gps_s - t_last_aiding_s
    aided = multisensor and aid_age_s <= cfg.max_aiding_age_s + _TOL_S
    if not (gnss_age_s <= cfg.max_inertial_coast_s + _TOL_S or aided):
        coast = f"inertial coasting {gnss_age_s:.1f} s without GNSS"
        if multisensor:
            coast += (
                f" and {aid_age_s:.1f} s without odometer/visual aiding"
                if np.isfinite(aid_age_s)
                else " and without odometer/visual aiding"
            )
        why.append(coast)
    if not sigma_h_m <= cfg.valid_sigma_h_m:
        why.append(f"horizontal sigma {sigma_h_m:.1f} m above valid_sigma_h_m {cfg.valid_sigma_h_m:g} m")
    return not why, "; ".join(why)


def horizontal_sigma_m(P: np.ndarray, ned: np.ndarray) -> float:
    """Horizontal 1σ [m] of the error covariance ``P`` (18, 18) in the local axes ``ned`` (rows
    north, east, down in ECEF, (3, 3))."""
    r = ned[:2]
    return float(np.sqrt(np.trace(r @ P[POS, POS] @ r.T)))


def _dops(block: MeasurementBlock, pr: list[int], ned: np.ndarray) -> tuple[float, float, float]:
    """(PDOP, HDOP, VDOP) of the pseudorange rows ``pr`` of ``block``; NaN below four rows or for a
    singular geometry."""
    if len(pr) < 4:
        return float("nan"), float("nan"), float("nan")
    g = np.c_[-block.H[pr][:, POS], np.ones(len(pr))]
    try:
        q = np.linalg.inv(g.T @ g)[:3, :3]
    except np.linalg.LinAlgError:
        return float("nan"), float("nan"), float("nan")
    enu = np.stack([ned[1], ned[0], -ned[2]])
    qe = enu @ q @ enu.T
    return float(np.sqrt(np.trace(q))), float(np.sqrt(qe[0, 0] + qe[1, 1])), float(np.sqrt(qe[2, 2]))


def solution_fix(
    t: float,
    ins: InsState,
    clock: ClockState,
    valid: bool,
    block: MeasurementBlock,
    used: np.ndarray,
    ned: np.ndarray,
) -> Fix:
    """The Fix at ``t``: the INS position extrapolated from its state time, its velocity, the GPS
    clock bias and drift; satellites and DOPs from the rows of ``block`` flagged in ``used`` (m,)."""
    pos = ins.pos_ecef_m + ins.vel_ecef_mps * (t - ins.t_gps_s)
    pr = [i for i, k in enumerate(block.kinds) if k == "pr" and used[i]]
    prns = tuple(block.prns[i] for i in pr)
    pdop, hdop, vdop = _dops(block, pr, ned)
    vel = ins.vel_ecef_mps.copy()
    return Fix(t, pos, vel, clock.bias_gps_m, clock.drift_mps, len(prns), valid, pdop, hdop, vdop, prns)
