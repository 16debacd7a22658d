import numpy as np
import pytest

from replaybench.core.errors import InputFormatError
from replaybench.core.gravity import somigliana_gravity_mps2
from replaybench.core.sensors import IMU_DTYPE
from replaybench.kernels.ins import mechanize_kernel
from replaybench.receiver.fusion.ins import (
    ImuCorrection,
    InsState,
    compensate_imu,
    ins_step,
    mechanize,
    mechanize_reference,
)
from replaybench.synth.imu import ImuConfig, ImuSimulator
from replaybench.synth.trajectory import KartLoopConfig, StaticConfig, UrbanGridConfig, WaypointsConfig

T0 = 1_325_000_000.0  # a GPS time in 2022
RATE_HZ = 400.0


def _rows_arrays(rows):
    f = np.stack([rows[f"f_{a}_mps2"] for a in "xyz"], -1)
    w = np.stack([rows[f"w_{a}_radps"] for a in "xyz"], -1)
    return rows["t_gps_s"], f, w


def _ideal_imu(traj, t_start, duration_s):
    sim = ImuSimulator(traj, ImuConfig(grade="ideal"), t_start, seed=0)
    return _rows_arrays(sim.rows(1, int(duration_s * RATE_HZ)))


def _truth_state(traj, t):
    st = traj.state(np.array([t]))
    return InsState(t, st.pos_ecef_m[0], st.vel_ecef_mps[0], st.C_b_e[0])


def _free_inertial_error(traj, t_start, duration_s=60.0):
    t, f, w = _ideal_imu(traj, t_start, duration_s)
    _, track = mechanize(_truth_state(traj, t_start), t, f, w)
    truth = traj.state(t)
    return np.linalg.norm(track.pos_ecef_m - truth.pos_ecef_m, axis=1), truth, w


def test_noise_free_kart_imu_reproduces_trajectory_within_0p1_m_after_60_s():
    traj = KartLoopConfig().build(T0, 300.0)
    err, truth, w = _free_inertial_error(traj, T0 + 5.0)
    speed = np.linalg.norm(truth.vel_ecef_mps, axis=1)
    assert speed.max() > 0.9 and np.abs(w[:, 2]).max() > 0.2  # it drives and turns in the window
    assert np.any(speed < 1e-6)  # and stands still (start and a stop)
    assert err[-1] < 0.1
    assert err.max() < 1e-3  # measured ~2e-6 m: the inverse mechanization is exact to rounding


def test_noise_free_urban_imu_reproduces_trajectory_with_turns_and_stops():
    traj = UrbanGridConfig().build(T0, 600.0)
    stop = traj.stop_intervals_gps_s[0]
    t_start = stop[0] - 10.0
    err, truth, w = _free_inertial_error(traj, t_start)
    speed = np.linalg.norm(truth.vel_ecef_mps, axis=1)
    assert speed.max() > 9.0 and np.any(speed < 1e-6)
    assert np.abs(w[:, 2]).max() > 0.3  # a right-angle turn inside the 60 s
    assert err[-1] < 0.1
    assert err.max() < 1e-3


def test_static_imu_shows_gravity_and_earth_rate_and_stays_put():
    lat = 45.0625
    traj = StaticConfig(position=(lat, 7.6622, 250.0), heading_deg=30.0).build(T0, 60.0)
    t, f, w = _ideal_imu(traj, T0, 60.0)
    assert np.linalg.norm(f, axis=1) == pytest.approx(somigliana_gravity_mps2(lat, 250.0), abs=1.5e-4)
    assert np.linalg.norm(w, axis=1) == pytest.approx(7.2921151467e-5, rel=1e-9)
    # Earth rate in NED is ω(cos L, 0, −sin L); the body is level, heading 30 deg
    psi, om = np.radians(30.0), 7.2921151467e-5
    expect = om * np.array([np.cos(np.radians(lat)) * np.cos(psi), -np.cos(np.radians(lat)) * np.sin(psi),
                            -np.sin(np.radians(lat))])
    assert np.allclose(w, expect, atol=1e-12)
    _, track = mechanize(_truth_state(traj, T0), t, f, w)
    assert np.linalg.norm(track.pos_ecef_m[-1] - traj.state(t[-1:]).pos_ecef_m[0]) < 1e-3


@pytest.mark.parametrize("n", [1, 7, 2000])
def test_numba_kernel_matches_numpy_reference(n):
    traj = UrbanGridConfig(initial_dwell_s=1.0).build(T0, 120.0)
    t, f, w = _ideal_imu(traj, T0 + 20.0, 6.0)
    st = _truth_state(traj, T0 + 20.0)
    dt = np.full(n, 1.0 / RATE_HZ)
    ref = mechanize_reference(st.pos_ecef_m, st.vel_ecef_mps, st.C_b_e, f[:n], w[:n], dt)
    ker = mechanize_kernel(st.pos_ecef_m.copy(), st.vel_ecef_mps.copy(), st.C_b_e.copy(),
                           np.ascontiguousarray(f[:n]), np.ascontiguousarray(w[:n]), dt)
    assert np.allclose(ker[0], ref[0], rtol=0.0, atol=1e-6)
    assert np.allclose(ker[1], ref[1], rtol=0.0, atol=1e-9)
    assert np.allclose(ker[2], ref[2], rtol=0.0, atol=1e-12)


def test_single_step_equals_one_kernel_step():
    traj = KartLoopConfig(initial_dwell_s=0.0).build(T0, 60.0)
    t, f, w = _ideal_imu(traj, T0 + 3.0, 0.01)
    st = _truth_state(traj, T0 + 3.0)
    one = ins_step(st, f[0], w[0], t[0] - st.t_gps_s)
    fin, _ = mechanize(st, t[:1], f[:1], w[:1])
    assert np.allclose(one.pos_ecef_m, fin.pos_ecef_m, atol=1e-9)
    assert one.t_gps_s == pytest.approx(t[0])


def test_bias_and_scale_compensation_inverts_the_sensor_model():
    traj = KartLoopConfig().build(T0, 60.0)
    t, f, w = _ideal_imu(traj, T0 + 5.0, 20.0)
    corr = ImuCorrection(np.array([0.02, -0.01, 0.03]), np.array([1e-4, -2e-4, 5e-5]),
                         np.array([1e-3, -2e-3, 5e-4]), np.array([3e-3, 1e-3, -1e-3]))
    f_meas = (1 + corr.accel_scale) * f + corr.accel_bias_mps2
    w_meas = (1 + corr.gyro_scale) * w + corr.gyro_bias_radps
    fc, wc = compensate_imu(f_meas, w_meas, corr)
    assert np.allclose(fc, f, atol=1e-12) and np.allclose(wc, w, atol=1e-15)
    st = _truth_state(traj, T0 + 5.0)
    a, _ = mechanize(st, t, f, w)
    b, _ = mechanize(st, t, f_meas, w_meas, corr)
    c, _ = mechanize(st, t, f_meas, w_meas)
    assert np.linalg.norm(a.pos_ecef_m - b.pos_ecef_m) < 1e-6
    assert np.linalg.norm(a.pos_ecef_m - c.pos_ecef_m) > 1.0  # uncompensated errors do grow


def test_mechanize_rejects_timestamps_that_do_not_increase():
    st = InsState(10.0, np.array([6.4e6, 0.0, 0.0]), np.zeros(3), np.eye(3))
    rows = np.zeros(3, dtype=IMU_DTYPE)
    rows["t_gps_s"] = [10.0025, 10.005, 10.005]
    _, f, w = _rows_arrays(rows)
    with pytest.raises(InputFormatError, match="row 2"):
        mechanize(st, rows["t_gps_s"], f, w)
    with pytest.raises(InputFormatError):
        mechanize(st, rows["t_gps_s"][:2], f[:1], w[:1])


def test_noise_free_integration_with_body_roll_in_turns():
    traj = UrbanGridConfig(roll_per_lateral_accel_deg=0.5).build(T0, 600.0)
    t_start = traj.stop_intervals_gps_s[0][0] - 10.0
    err, truth, w = _free_inertial_error(traj, t_start)
    roll = truth.rpy_rad[:, 0]
    assert np.degrees(np.abs(roll).max()) > 1.0  # ≈ 0.5 deg per m/s² at up to 2.5 m/s²
    assert np.abs(w[:, 0]).max() > 0.01  # the gyros see the roll rate
    turning = np.abs(w[:, 2]) > 0.2
    # outward: left side down (negative roll) in a right turn
    assert np.all(np.sign(roll[turning]) == -np.sign(w[turning, 2]))
    assert err[-1] < 0.1 and err.max() < 1e-3


def test_noise_free_integration_on_a_hilly_waypoint_path():
    cfg = WaypointsConfig(frame="enu", origin=(45.0625, 7.6622, 250.0), max_speed_mps=8.0,
                          initial_dwell_s=1.0,
                          waypoints=[(0, 0, 0), (150, 0, 4), (150, 120, -2), (0, 120, 3)])
    traj = cfg.build(T0, 120.0)
    err, truth, w = _free_inertial_error(traj, T0)
    assert np.degrees(np.abs(truth.rpy_rad[:, 1]).max()) > 1.0
    assert err[-1] < 0.1 and err.max() < 1e-3
