import numpy as np
import pytest
from pydantic import ValidationError

from replaybench.core.gravity import gravity_ecef
from replaybench.core.rotations import OMEGA_IE_E_RADPS
from replaybench.core.sensors import IMU_DTYPE
from replaybench.dsp.allan import FLICKER_FLOOR_RATIO, overlapping_adev
from replaybench.synth.imu import G0_MPS2, ImuConfig, ImuSimulator, true_imu
from replaybench.synth.trajectory import KartLoopConfig, StaticConfig, UrbanGridConfig

T0 = 1_325_000_000.0


def _fw(rows):
    return (np.stack([rows[f"f_{a}_mps2"] for a in "xyz"], -1),
            np.stack([rows[f"w_{a}_radps"] for a in "xyz"], -1))


def test_true_specific_force_and_rate_match_the_analytic_kinematics():
    traj = UrbanGridConfig(initial_dwell_s=2.0).build(T0, 300.0)
    t = T0 + np.arange(1, 400 * 150 + 1) / 400.0
    f, w = true_imu(traj, T0, t)
    mid = traj.state(t - 1.0 / 800.0)
    # f = C_e_b (a + 2 Ω_ie × v − g): independent of the inverse-mechanization algebra
    f_e = mid.acc_ecef_mps2 + 2 * np.cross(OMEGA_IE_E_RADPS, mid.vel_ecef_mps) - gravity_ecef(mid.pos_ecef_m)
    f_ref = np.einsum("nji,nj->ni", mid.C_b_e, f_e)
    err_f = np.abs(f - f_ref).max(axis=1)
    err_w = np.abs(w - traj.angular_rate_body(t - 1.0 / 800.0)).max(axis=1)
    # interval means equal mid-point values except where curvature starts/ends (kinks in time)
    assert np.percentile(err_f, 99) < 1e-5 and err_f.max() < 2e-3
    assert np.percentile(err_w, 99) < 1e-6 and err_w.max() < 1e-4
    assert np.abs(w[:, 2]).max() > 0.3 and np.abs(f[:, 1]).max() > 2.0  # it really turns


def test_same_seed_gives_bit_identical_rows_whatever_the_batch_split():
    traj = KartLoopConfig().build(T0, 60.0)
    a = ImuSimulator(traj, ImuConfig(), T0, seed=42).rows(1, 2000)
    sim = ImuSimulator(traj, ImuConfig(), T0, seed=42)
    b = np.concatenate([sim.rows(1, 333), sim.rows(334, 1500), sim.rows(1501, 2000)])
    assert a.dtype == IMU_DTYPE and a.tobytes() == b.tobytes()
    c = ImuSimulator(traj, ImuConfig(), T0, seed=43).rows(1, 2000)
    assert a.tobytes() != c.tobytes()
    with pytest.raises(ValueError):
        sim.rows(10, 20)


def test_error_model_overrides_and_validation():
    m = ImuConfig(grade="tactical", gyro_bias_instability_dph=0.5).error_model()
    assert m.gyro_bias_instability_dph == 0.5 and m.gyro_noise_density_dps_rthz == pytest.approx(0.125 / 60)
    assert ImuConfig().error_model().gyro_bias_instability_dph == 10.0
    with pytest.raises(ValidationError):
        ImuConfig(grade="navigation")
    with pytest.raises(ValidationError):
        ImuConfig(gyro_noise_density_dps_rthz=-1.0)
    with pytest.raises(ValidationError):
        ImuConfig(gyro_arw=0.1)


def test_scale_factor_and_turn_on_bias_follow_the_model():
    traj = StaticConfig(position=(45.0, 7.0, 0.0)).build(T0, 10.0)
    cfg = ImuConfig(gyro_noise_density_dps_rthz=0.0, accel_noise_density_ug_rthz=0.0,
                    gyro_bias_instability_dph=0.0, accel_bias_instability_ug=0.0)
    sim = ImuSimulator(traj, cfg, T0, seed=5)
    f, w = _fw(sim.rows(1, 400))
    f0, w0 = _fw(ImuSimulator(traj, ImuConfig(grade="ideal"), T0, seed=5).rows(1, 400))
    tb = sim.true_biases()
    assert np.allclose(f, (1 + tb["accel_scale"]) * f0 + tb["accel_bias_mps2"], atol=1e-12)
    assert np.allclose(w, (1 + tb["gyro_scale"]) * w0 + tb["gyro_bias_radps"], atol=1e-15)


def test_static_allan_deviation_shows_configured_random_walk_and_bias_instability():
    """Must-show: 2 h static consumer-MEMS log at 100 Hz; ARW at τ = 1 s and the bias-instability
    floor (peak of σ² − N²/τ, = 0.664 B by construction of the Gauss-Markov σ) within 20 %."""
    rate, duration = 100.0, 7200.0
    cfg = ImuConfig(grade="consumer-mems", rate_hz=rate)
    traj = StaticConfig(position=(45.0625, 7.6622, 250.0)).build(T0, duration)
    sim = ImuSimulator(traj, cfg, T0, seed=2024)
    chunks = [sim.rows(k, k + 5999) for k in range(1, int(duration * rate), 6000)]
    f, w = _fw(np.concatenate(chunks))
    m = cfg.error_model()
    m_clusters = np.unique(np.round(np.logspace(0, np.log10(duration * rate / 8), 40)).astype(int))
    for y, density, instability, corr_s in (
        (np.degrees(w) * 3600.0, m.gyro_noise_density_dps_rthz * 3600.0, m.gyro_bias_instability_dph,
         m.gyro_bias_corr_time_s),
        (f / G0_MPS2 * 1e6, m.accel_noise_density_ug_rthz, m.accel_bias_instability_ug,
         m.accel_bias_corr_time_s),
    ):
        tau, adev = overlapping_adev(y, rate, m=m_clusters)
        avar = np.mean(adev**2, axis=1)  # three axes of the triad
        arw = np.sqrt(np.interp(0.0, np.log(tau), avar))
        assert arw == pytest.approx(density, rel=0.2)
        gm_band = (tau >= 0.3 * corr_s) & (tau <= 10.0 * corr_s)  # where the bias term dominates
        floor = np.sqrt(np.max((avar - density**2 / tau)[gm_band]))
        assert floor / FLICKER_FLOOR_RATIO == pytest.approx(instability, rel=0.2)
