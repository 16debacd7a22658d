"""Aiding measurement models (aiding.py): each H row against the exact nonlinear measurement of a
perturbed state, and the innovations against hand-computed values."""

import numpy as np
import pytest

from replaybench.core.frames import geodetic_to_ecef
from replaybench.core.rotations import OMEGA_IE_E_RADPS, euler_to_dcm, ned_to_ecef_dcm, so3_exp
from replaybench.receiver.fusion import aiding
from replaybench.receiver.fusion.error_model import ATT, BG, N_STATES, VEL
from replaybench.receiver.fusion.ins import InsState, ins_step

LAT, LON = 60.17, 24.94


def _ins(yaw_rad=0.6, v_fwd_mps=9.0, v_lat_mps=0.0):
    pos = geodetic_to_ecef(LAT, LON, 20.0)
    C = ned_to_ecef_dcm(np.radians(LAT), np.radians(LON)) @ euler_to_dcm(0.01, 0.02, yaw_rad)
    return InsState(0.0, pos, C @ np.array([v_fwd_mps, v_lat_mps, 0.0]), C)


def _perturbed(ins, dx):
    """The true state for an error dx (truth − estimate)."""
    return InsState(0.0, ins.pos_ecef_m + dx[0:3], ins.vel_ecef_mps + dx[VEL], so3_exp(dx[ATT]) @ ins.C_b_e)


def test_body_velocity_rows_match_the_nonlinear_measurement():
    ins = _ins()
    dx = np.zeros(N_STATES)
    dx[VEL], dx[ATT] = [0.03, -0.02, 0.01], [1e-3, -2e-3, 4e-3]
    true = _perturbed(ins, dx)
    v_hat, H = aiding.body_velocity_rows(ins)
    v_true = true.C_b_e.T @ true.vel_ecef_mps
    np.testing.assert_allclose(v_true - v_hat, H @ dx, atol=3e-4)  # second order: |ψ|²v/2 + |ψ||δv| ≈ 3e-4
    assert np.linalg.norm(v_true - v_hat) > 0.02


def test_odometer_and_nhc_innovations():
    ins = _ins(v_fwd_mps=9.0, v_lat_mps=0.2)
    odo = aiding.odometer_block(ins, 9.3, noise_mps=0.05, scale_sigma=0.01)
    assert odo.innovation[0] == pytest.approx(0.3)
    assert odo.r_var[0] == pytest.approx(0.05**2 + (0.01 * 9.3) ** 2)
    nhc = aiding.nhc_block(ins, 0.05)
    np.testing.assert_allclose(nhc.innovation, [-0.2, 0.0], atol=1e-12)
    assert nhc.size == 2 and nhc.kinds == ["nhc", "nhc"]


def test_zupt_and_zaru():
    ins = _ins(v_fwd_mps=0.0)
    ins.vel_ecef_mps = np.array([0.01, -0.02, 0.03])
    z = aiding.zupt_block(ins, 0.02)
    np.testing.assert_allclose(z.innovation, [-0.01, 0.02, -0.03])
    db = np.array([1e-4, -2e-4, 3e-4])  # compensated gyro = Earth rate in the body frame + bias error
    zr = aiding.zaru_block(ins, ins.C_b_e.T @ OMEGA_IE_E_RADPS + db, 1e-3)
    np.testing.assert_allclose(zr.innovation, db, atol=1e-15)
    np.testing.assert_array_equal(zr.H[:, BG], np.eye(3))


def _yaw(ins):
    ned = ned_to_ecef_dcm(np.radians(LAT), np.radians(LON))
    x_n = ned.T @ ins.C_b_e[:, 0]
    return np.arctan2(x_n[1], x_n[0])


def test_visual_heading_row_predicts_the_gyro_bias_heading_drift():
    """Mechanize the attitude with the true rate and with a gyro bias error for 0.1 s: the yaw-change
    difference is H δb_g."""
    ins = _ins(v_fwd_mps=0.0)
    w_true = np.array([0.0, 0.0, 0.2])
    f = ins.C_b_e.T @ np.array([0.0, 0.0, 0.0])
    db_g = np.array([2e-3, -1e-3, 5e-3])  # δb_g = b − b̂: the estimate's compensated rate is ω + δb_g
    truth, est = ins.copy(), ins.copy()
    for _ in range(40):
        truth = ins_step(truth, f, w_true, 0.0025)
        est = ins_step(est, f, w_true + db_g, 0.0025)
    d_true, d_est = _yaw(truth) - _yaw(ins), _yaw(est) - _yaw(ins)
    down = ned_to_ecef_dcm(np.radians(LAT), np.radians(LON))[:, 2]
    blk = aiding.visual_heading_block(est, down, 0.1, d_true, d_est, 0.003)
    dx = np.zeros(N_STATES)
    dx[BG] = db_g
    assert blk.innovation[0] == pytest.approx(float(blk.H[0] @ dx), rel=0.02, abs=2e-6)
    assert abs(blk.innovation[0]) > 4e-4


def test_visual_translation_is_a_mean_speed():
    ins = _ins(v_fwd_mps=5.0)
    blk = aiding.visual_translation_block(ins, 0.1, 0.52, mean_forward_mps=5.0, sigma_m=0.03)
    assert blk.innovation[0] == pytest.approx(0.2)
    assert blk.r_var[0] == pytest.approx((0.03 / 0.1) ** 2)
    assert aiding.wrap_angle_rad(3 * np.pi / 2) == pytest.approx(-np.pi / 2)
