"""EKF maths (ekf.py) and the 18-state error model (error_model.py).

Oracles: closed-form Kalman posteriors, the exact discretisation of nilpotent models, and the
mechanization itself (the linear error model must predict how the difference between two
mechanized trajectories evolves)."""

import numpy as np
import pytest

from replaybench.core.errors import ConfigError
from replaybench.core.frames import geodetic_to_ecef
from replaybench.core.gravity import gravity_ecef
from replaybench.core.rotations import euler_to_dcm, ned_to_ecef_dcm, so3_exp, so3_log
from replaybench.receiver.fusion.ekf import ErrorStateEkf, chi2_gate_threshold, discretize
from replaybench.receiver.fusion.error_model import (
    ATT,
    BA,
    BG,
    CLK_GAL,
    CLK_GPS,
    DRIFT,
    N_NOISE,
    N_STATES,
    POS,
    VEL,
    ProcessNoise,
    error_dynamics,
    noise_input,
    noise_psd,
)
from replaybench.receiver.fusion.ins import InsState, ins_step

NOISE = ProcessNoise(1e-3, 1e-4, 1e-2, 300.0, 5e-4, 300.0, 0.1, 0.1)


def test_discretize_is_exact_for_a_nilpotent_model():
    # constant velocity: F² = 0, so Φ = I + Fτ exactly; Q_d[1,1] = qτ and Q_d[0,1] = qτ²/2 exactly
    F = np.array([[0.0, 1.0], [0.0, 0.0]])
    G = np.array([[0.0], [1.0]])
    phi, qd = discretize(F, G, np.array([2.0]), 0.1)
    np.testing.assert_allclose(phi, [[1.0, 0.1], [0.0, 1.0]], atol=1e-15)
    assert qd[1, 1] == pytest.approx(2.0 * 0.1)
    assert qd[0, 1] == pytest.approx(2.0 * 0.1**2 / 2)
    assert qd[0, 0] == pytest.approx(2.0 * 0.1**3 / 3, rel=0.6)  # trapezoidal: τ³/2 vs exact τ³/3


def test_scalar_update_matches_closed_form():
    kf = ErrorStateEkf(np.array([[4.0]]))
    res = kf.update(np.array([2.0]), np.array([[1.0]]), np.array([1.0]))
    assert res.dx[0] == pytest.approx(4.0 / 5.0 * 2.0)
    assert kf.P[0, 0] == pytest.approx(4.0 * 1.0 / 5.0)
    assert res.nis[0] == pytest.approx(4.0 / 5.0)


def test_joseph_update_equals_the_standard_form_and_stays_symmetric():
    rng = np.random.default_rng(3)
    a = rng.standard_normal((6, 6))
    P = a @ a.T + 6 * np.eye(6)
    H = rng.standard_normal((4, 6))
    r = np.array([0.5, 1.0, 2.0, 0.1])
    nu = rng.standard_normal(4)
    kf = ErrorStateEkf(P)
    res = kf.update(nu, H, r)
    S = H @ P @ H.T + np.diag(r)
    K = P @ H.T @ np.linalg.inv(S)
    np.testing.assert_allclose(res.dx, K @ nu, rtol=1e-10)
    np.testing.assert_allclose(kf.P, P - K @ H @ P, rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(kf.P, kf.P.T)
    assert np.all(np.linalg.eigvalsh(kf.P) > 0)


def test_gate_rejects_an_outlier_and_keeps_the_rest():
    assert chi2_gate_threshold(0.05) == pytest.approx(3.841, abs=1e-3)
    kf = ErrorStateEkf(np.eye(2), gate_nis=chi2_gate_threshold(1e-3))
    res = kf.update(np.array([0.5, 20.0]), np.eye(2), np.array([1.0, 1.0]))
    assert res.accepted.tolist() == [True, False]
    assert res.dx[1] == 0.0 and res.dx[0] == pytest.approx(0.25)
    assert kf.n_rejected == 1 and kf.n_accepted == 1
    with pytest.raises(ConfigError, match="gate_probability"):
        chi2_gate_threshold(1.5)


def test_noise_matrices_shapes_and_gauss_markov_psd():
    G = noise_input(np.eye(3))
    assert G.shape == (N_STATES, N_NOISE)
    q = noise_psd(NOISE)
    assert q[6] == pytest.approx(2 * 1e-2**2 / 300.0)  # 2σ²/τ
    F = error_dynamics(geodetic_to_ecef(45.0, 7.0, 250.0), np.eye(3), np.array([0.0, 0.0, -9.8]), NOISE)
    assert F[CLK_GPS, DRIFT] == 1.0 and F[CLK_GAL, DRIFT] == 1.0
    assert F[BA, BA][0, 0] == pytest.approx(-1 / 300.0)


def _state(pos, vel, C):
    return InsState(0.0, pos.copy(), vel.copy(), C.copy())


def test_error_model_predicts_the_growth_of_a_mechanization_difference():
    """Truth and an estimate offset by δx (truth − estimate) are both mechanized for 1 s; the
    estimate's IMU is compensated with biases off by δb_a, δb_g. Φ δx₀ must predict δx(1 s)."""
    lat, lon = 45.06, 7.66
    pos = geodetic_to_ecef(lat, lon, 250.0)
    C = ned_to_ecef_dcm(np.radians(lat), np.radians(lon)) @ euler_to_dcm(0.02, -0.01, 0.7)
    vel = C @ np.array([8.0, 0.0, 0.0])
    w_b = np.array([0.01, -0.02, 0.15])  # a turn
    f_b = C.T @ (-gravity_ecef(pos)) + np.array([0.5, 1.2, 0.0])  # accelerating and turning
    dx = np.zeros(N_STATES)
    dx[POS], dx[VEL], dx[ATT] = [1.0, -2.0, 0.5], [0.05, 0.02, -0.03], [2e-3, -1e-3, 3e-3]
    dx[BA], dx[BG] = [2e-3, -1e-3, 3e-3], [1e-4, -2e-4, 5e-5]
    truth = _state(pos, vel, C)
    est = _state(pos - dx[POS], vel - dx[VEL], so3_exp(-dx[ATT]) @ C)
    dt, n = 0.0025, 400
    phi_total = np.eye(N_STATES)
    for k in range(n):
        if k % 8 == 0:  # 50 Hz covariance-rate propagation, as the navigator does
            F = error_dynamics(est.pos_ecef_m, est.C_b_e, f_b + dx[BA], NOISE)
            phi, _ = discretize(F, noise_input(est.C_b_e), noise_psd(NOISE), 8 * dt)
            phi_total = phi @ phi_total
        truth = ins_step(truth, f_b, w_b, dt)
        est = ins_step(est, f_b + dx[BA], w_b + dx[BG], dt)  # f̂ = f + δb_a (δb = b − b̂)
    got = np.concatenate(
        [
            truth.pos_ecef_m - est.pos_ecef_m,
            truth.vel_ecef_mps - est.vel_ecef_mps,
            so3_log(truth.C_b_e @ est.C_b_e.T),
        ]
    )
    pred = (phi_total @ dx)[:9]
    np.testing.assert_allclose(got[6:9], pred[6:9], atol=3e-6)  # attitude [rad]; changes by ~1.5e-4
    np.testing.assert_allclose(got[3:6], pred[3:6], atol=1e-4)  # velocity [m/s]; changes by ~1.5e-2
    np.testing.assert_allclose(got[0:3], pred[0:3], atol=1e-4)  # position [m]; changes by ~5e-2
    # the model explains the change: its residual is far below the change itself
    assert np.linalg.norm(got[3:6] - pred[3:6]) < 0.05 * np.linalg.norm(got[3:6] - dx[VEL])
