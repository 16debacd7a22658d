"""The TC navigators' output stage (fusion.tc_fix): the validity rule at its time limits and the DOPs
of the accepted pseudorange rows against the closed form of a symmetric geometry."""

import math

import numpy as np
import pytest

from replaybench.core.frames import geodetic_to_ecef, rot_ecef_to_enu
from replaybench.receiver.fusion.error_model import N_STATES, POS
from replaybench.receiver.fusion.gnss_updates import ClockState, MeasurementBlock
from replaybench.receiver.fusion.ins import InsState
from replaybench.receiver.fusion.tc_config import TcConfig
from replaybench.receiver.fusion.tc_fix import fix_validity, horizontal_sigma_m, solution_fix

CFG = TcConfig()  # max_inertial_coast_s 1.5, max_aiding_age_s 2.0, valid_sigma_h_m 25


def test_gnss_age_limits_a_fix_to_the_coasting_window():
    assert fix_validity(CFG, False, 101.5, 100.0, -math.inf, 3.0) == (True, "")
    valid, why = fix_validity(CFG, False, 101.6, 100.0, -math.inf, 3.0)
    assert not valid and why == "inertial coasting 1.6 s without GNSS"


def test_speed_aiding_keeps_only_the_multisensor_solution_valid():
    assert fix_validity(CFG, True, 110.0, 100.0, 108.0, 3.0) == (True, "")
    assert not fix_validity(CFG, False, 110.0, 100.0, 108.0, 3.0)[0]  # aiding ignored in tc
    valid, why = fix_validity(CFG, True, 110.0, 100.0, -math.inf, 3.0)
    assert not valid and why == "inertial coasting 10.0 s without GNSS and without odometer/visual aiding"


def test_horizontal_sigma_above_the_limit_is_not_a_fix_even_with_gnss():
    valid, why = fix_validity(CFG, False, 100.0, 100.0, -math.inf, 25.5)
    assert not valid and why == "horizontal sigma 25.5 m above valid_sigma_h_m 25 m"


def _site(lat_deg=48.0, lon_deg=11.0):
    r_enu = rot_ecef_to_enu(lat_deg, lon_deg)  # rows east, north, up in ECEF
    ned = np.stack([r_enu[1], r_enu[0], -r_enu[2]])
    return np.asarray(geodetic_to_ecef(lat_deg, lon_deg, 500.0), float), r_enu, ned


def test_horizontal_sigma_is_the_root_of_the_east_north_variances():
    _, r_enu, ned = _site()
    P = np.eye(N_STATES)
    P[POS, POS] = r_enu.T @ np.diag([4.0, 9.0, 100.0]) @ r_enu  # σ_e 2 m, σ_n 3 m, σ_u 10 m
    assert horizontal_sigma_m(P, ned) == pytest.approx(math.sqrt(13.0), rel=1e-12)


def test_dops_of_a_zenith_plus_three_satellites_at_30_degrees():
    """Zenith + three satellites at 30° elevation 120° apart: GᵀG = 9/8 I in east/north and
    [[7/4, 5/2], [5/2, 4]] in (up, clock), so HDOP² = 16/9, VDOP² = 16/3, PDOP² = 64/9."""
    pos, r_enu, ned = _site()
    c, s = math.cos(math.radians(30.0)), 0.5
    los_enu = [(0.0, 0.0, 1.0)] + [(c * math.sin(a), c * math.cos(a), s) for a in np.radians([0, 120, 240])]
    u = np.array(los_enu) @ r_enu  # ECEF line-of-sight vectors
    H = np.zeros((5, N_STATES))
    H[:4, POS] = -u
    block = MeasurementBlock(np.zeros(5), H, np.ones(5), [1, 2, 3, 4, 5], ["pr"] * 4 + ["prr"])
    ins = InsState(100.0, pos, np.array([1.0, 2.0, 3.0]), np.eye(3))
    fix = solution_fix(100.5, ins, ClockState(7.0, 9.0, 0.25), True, block, np.ones(5, bool), ned)
    assert fix.prns == (1, 2, 3, 4) and fix.n_sats == 4 and fix.valid
    assert fix.hdop == pytest.approx(4.0 / 3.0, rel=1e-9)
    assert fix.vdop == pytest.approx(4.0 / math.sqrt(3.0), rel=1e-9)
    assert fix.pdop == pytest.approx(8.0 / 3.0, rel=1e-9)
    np.testing.assert_allclose(fix.ecef_m, pos + 0.5 * np.array([1.0, 2.0, 3.0]), rtol=0, atol=1e-9)
    assert (fix.clock_bias_m, fix.clock_drift_mps) == (7.0, 0.25)  # the GPS-time bias
    dropped = solution_fix(100.5, ins, ClockState(), True, block, np.array([1, 1, 1, 0, 1], bool), ned)
    assert dropped.prns == (1, 2, 3) and math.isnan(dropped.pdop)  # rejected rows do not count
