"""Carrier-phase range-rate rows (fusion.carrier_rate) against the orbit/atmosphere oracle: an
antenna moving 1 s at constant velocity, carrier phase = (pseudorange + drift·t)/λ."""

import numpy as np
import pytest
from fusion_sim import NAV, T0_GPS_S
from test_tc import _truth_obs, _visible

from replaybench.core.constants import C_MPS, F_L1_HZ
from replaybench.core.frames import geodetic_to_ecef
from replaybench.core.records import Observation
from replaybench.receiver.fusion.carrier_rate import CarrierRateRows
from replaybench.receiver.fusion.error_model import DRIFT, N_STATES, VEL
from replaybench.receiver.fusion.gnss_updates import ClockState, GnssMeasurementConfig, SatelliteSource

LAMBDA_M = C_MPS / F_L1_HZ
DRIFT_MPS = 12.0


def _epoch(t, pos, lock_s):
    out = []
    for prn in range(1, 33):
        if not _visible(prn, t, pos):
            continue
        o, _ = _truth_obs(prn, t, pos)
        phase = (o.pseudorange_m + DRIFT_MPS * (t - T0_GPS_S)) / LAMBDA_M  # RINEX sign: grows with range
        out.append(Observation(t, prn, o.pseudorange_m, 0.0, phase, 45.0, lock_s))
    return out


def _rows(vel_est, lock_1_s=11.0, drift_est=DRIFT_MPS):
    p0 = geodetic_to_ecef(45.0625, 7.6622, 250.0)
    v = np.array([3.0, -2.0, 0.5])
    t0, t1 = T0_GPS_S + 30.0, T0_GPS_S + 31.0
    rows = CarrierRateRows(0.02)
    src, cfg = SatelliteSource(NAV), GnssMeasurementConfig()
    obs0, obs1 = _epoch(t0, p0, 10.0), _epoch(t1, p0 + v, lock_1_s)
    used = {o.prn for o in obs1 if _truth_obs(o.prn, t1, p0 + v)[1] >= 10.0}  # the TC elevation mask
    clk = ClockState(0.0, 0.0, drift_est)
    first = rows.rows(obs0, used, t0, p0, np.zeros(3), clk, src, cfg)
    blk = rows.rows(obs1, used, t1, p0 + v, np.asarray(vel_est, float) * 1.0, clk, src, cfg)
    return first, blk, v


def test_rows_match_the_oracle_and_their_jacobian():
    first, blk, v = _rows([3.0, -2.0, 0.5])
    assert first.size == 0  # nothing to difference at the first epoch
    assert blk.size >= 5 and set(blk.kinds) == {"cprr"}
    # exact displacement: a few mm/s (the geodetic site is reused within 10 m: atmosphere at the
    # old height and elevation), well inside the rows' 20 mm/s
    np.testing.assert_allclose(blk.innovation, 0.0, atol=4e-3)
    dv = np.array([0.05, 0.02, -0.03])
    _, off, _ = _rows(v - dv, drift_est=DRIFT_MPS - 0.04)  # estimate = truth − error
    dx = np.zeros(N_STATES)
    dx[VEL], dx[DRIFT] = dv, 0.04
    np.testing.assert_allclose(off.innovation, off.H @ dx, atol=5e-3)
    assert np.abs(off.innovation).max() > 0.02


def test_a_lock_reset_between_the_epochs_gives_no_row():
    _, blk, _ = _rows([3.0, -2.0, 0.5], lock_1_s=0.5)
    assert blk.size == 0
    assert pytest.approx(0.02**2) == CarrierRateRows(0.02).sigma_mps**2
