import numpy as np
import pytest

from replaybench.core.constants import OMEGA_E_DOT_RADPS
from replaybench.core.errors import InputFormatError
from replaybench.core.frames import geodetic_to_ecef, rot_ecef_to_ned
from replaybench.core.gravity import gravity_ecef
from replaybench.core.rotations import euler_to_dcm
from replaybench.receiver.fusion.alignment import align_static, gyrocompass, initial_state, level
from replaybench.synth.imu import ImuConfig, ImuSimulator
from replaybench.synth.trajectory import StaticConfig

T0 = 1_325_000_000.0
LAT, LON, H = 45.0625, 7.6622, 250.0


def _static_rows(grade, heading_deg, duration_s, seed=11, rate_hz=400.0):
    traj = StaticConfig(position=(LAT, LON, H), heading_deg=heading_deg).build(T0, duration_s)
    sim = ImuSimulator(traj, ImuConfig(grade=grade, rate_hz=rate_hz), T0, seed)
    rows = sim.rows(1, int(duration_s * rate_hz))
    return (np.stack([rows[f"f_{a}_mps2"] for a in "xyz"], -1),
            np.stack([rows[f"w_{a}_radps"] for a in "xyz"], -1))


@pytest.mark.parametrize("rpy_deg", [(0.0, 0.0, 0.0), (3.0, -2.0, 125.0), (-10.0, 15.0, -60.0)])
def test_levelling_and_gyrocompassing_are_exact_on_error_free_data(rpy_deg):
    r, p, y = np.radians(rpy_deg)
    c_b_n = euler_to_dcm(r, p, y)
    c_e_n = rot_ecef_to_ned(LAT, LON)
    g_n = c_e_n @ gravity_ecef(geodetic_to_ecef(LAT, LON, H))
    w_n = c_e_n @ np.array([0.0, 0.0, OMEGA_E_DOT_RADPS])
    f_b, w_b = c_b_n.T @ (-g_n), c_b_n.T @ w_n
    roll, pitch = level(f_b)
    # the J2 gravity vector is tilted from the normal by < 2e-5 rad, which bounds the error
    assert roll == pytest.approx(r, abs=3e-5) and pitch == pytest.approx(p, abs=3e-5)
    assert gyrocompass(w_b, r, p) == pytest.approx(y, abs=1e-9)


def test_consumer_mems_levelling_within_0p1_deg_with_given_heading():
    f, w = _static_rows("consumer-mems", 40.0, 60.0)
    res = align_static(f, w, heading_rad=np.radians(40.0))
    assert res.heading_source == "given"
    assert abs(np.degrees(res.roll_rad)) < 0.1 and abs(np.degrees(res.pitch_rad)) < 0.1
    assert res.yaw_rad == pytest.approx(np.radians(40.0))


def test_tactical_gyrocompass_heading_within_predicted_error():
    duration_s = 300.0
    f, w = _static_rows("tactical", -70.0, duration_s, rate_hz=100.0)
    res = align_static(f, w)
    assert res.heading_source == "gyrocompass"
    assert abs(np.degrees(res.roll_rad)) < 0.1 and abs(np.degrees(res.pitch_rad)) < 0.1
    err_deg = np.degrees(np.angle(np.exp(1j * (res.yaw_rad + np.radians(70.0)))))
    m = ImuConfig(grade="tactical").error_model()
    # 1σ heading error: total east-gyro bias (turn-on, Gauss-Markov σ = 1.075 B) and the
    # averaged ARW, divided by the horizontal Earth rate (15.04 cos L deg/h)
    bias_dph = np.sqrt(m.gyro_turn_on_bias_dph**2 + (1.075 * m.gyro_bias_instability_dph) ** 2
                       + (m.gyro_noise_density_dps_rthz * 3600 / np.sqrt(duration_s)) ** 2)
    sigma_deg = np.degrees(bias_dph / (15.041 * np.cos(np.radians(LAT))))
    assert sigma_deg < 10.0
    assert abs(err_deg) < 3.0 * sigma_deg


def test_initial_state_puts_the_body_in_ecef():
    f, w = _static_rows("ideal", 90.0, 1.0)
    res = align_static(f, w)
    st = initial_state(T0, geodetic_to_ecef(LAT, LON, H), res)
    east_e = rot_ecef_to_ned(LAT, LON).T @ np.array([0.0, 1.0, 0.0])
    assert np.allclose(st.C_b_e[:, 0], east_e, atol=1e-6)  # heading 90 deg: body x points east
    assert np.all(st.vel_ecef_mps == 0.0)


def test_alignment_rejects_bad_input():
    with pytest.raises(InputFormatError):
        align_static(np.zeros((0, 3)), np.zeros((0, 3)))
    with pytest.raises(InputFormatError):
        align_static(np.zeros((5, 3)), np.zeros((4, 3)))
