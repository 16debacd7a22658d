"""The tc and tc-ms navigators on measurement-level scenarios (fusion_sim): real broadcast
ephemerides, a synth trajectory, consumer-MEMS IMU, odometer and camera logs, C/N0-weighted
noise; the GNSS-only baseline is the snapshot WLS (gnss.spp) on the same observations.

Must-show checks: open-sky kart accuracy and availability, a 25 s GNSS outage, position NEES
consistency (Monte Carlo), bias convergence on a manoeuvring drive."""

import numpy as np
import pytest
from fusion_sim import (
    NAV,
    T0_GPS_S,
    horizontal_errors,
    hpe95,
    make_run,
    wls_fixes,
)
from scipy.stats import chi2

from replaybench.core.constants import C_MPS
from replaybench.core.errors import ConfigError
from replaybench.core.frames import azimuth_elevation, ecef_to_geodetic, geodetic_to_ecef
from replaybench.core.records import Observation
from replaybench.core.rotations import so3_exp
from replaybench.gnss.atmosphere import klobuchar_delay_m, saastamoinen_delay_m
from replaybench.gnss.orbit import geometric_range, sat_clock, sat_pos_vel
from replaybench.receiver.fusion.error_model import ATT, BA, BG, CLK_GAL, CLK_GPS, N_STATES
from replaybench.receiver.fusion.gnss_updates import (
    ClockState,
    GnssMeasurementConfig,
    SatelliteSource,
    gnss_measurements,
    measurement_rows,
    predict_satellites,
)
from replaybench.receiver.fusion.ins import InsState
from replaybench.receiver.fusion.tc import build_tc, build_tc_ms
from replaybench.receiver.fusion.tc_config import TcConfig, tc_config_from
from replaybench.synth.imu import ImuConfig, ImuSimulator
from replaybench.synth.odometer import OdometerConfig
from replaybench.synth.sensors import SensorsConfig, sensor_seed
from replaybench.synth.trajectory import KartLoopConfig, UrbanGridConfig
from replaybench.synth.visual import VisualConfig

KART = KartLoopConfig(initial_dwell_s=5.0)
SCORE_FROM_S = 10.0  # both filters output SPP fixes until they are initialised (~7 s); score after


def _run_nav(builder, run, config=None):
    nav = builder(config, NAV)
    fixes = list(nav.run(run.epochs, run.sensors))
    return nav, fixes


@pytest.fixture(scope="module")
def kart():
    run = make_run(KART, 60.0, seed=1)
    t_rel = np.array([t for t, _ in run.epochs]) - T0_GPS_S
    out = {"run": run, "scored": t_rel >= SCORE_FROM_S, "wls": wls_fixes(run)}
    out["tc_nav"], out["tc_cov"] = _fixes_with_covariance(run)
    out["tc"] = [fix for fix, _ in out["tc_cov"]]
    out["ms_nav"], out["tc-ms"] = _run_nav(build_tc_ms, run)
    return out


def test_config_errors_name_the_field():
    with pytest.raises(ConfigError, match="filter_rate_hz"):
        tc_config_from({"filter_rate_hz": -5})
    with pytest.raises(ConfigError, match="unknown_field"):
        tc_config_from({"unknown_field": 1})
    with pytest.raises(ConfigError, match="nav"):
        build_tc({})
    assert tc_config_from(None) == TcConfig()
    assert tc_config_from({"gnss": {"cn0_mask_dbhz": 30}}).gnss.cn0_mask_dbhz == 30


def test_open_sky_kart_tc_beats_wls_with_full_availability(kart):
    run, scored = kart["run"], kart["scored"]
    h_w, v_w = horizontal_errors(run, kart["wls"])
    h_tc, v_tc = horizontal_errors(run, kart["tc"])
    h_ms, v_ms = horizontal_errors(run, kart["tc-ms"])
    assert v_w.all() and v_tc.all() and v_ms.all()  # 100 % availability, from the first epoch
    assert kart["tc_nav"].initialised and kart["ms_nav"].initialised
    assert hpe95(h_tc, scored) <= hpe95(h_w, scored)
    assert hpe95(h_ms, scored) <= hpe95(h_w, scored)
    assert hpe95(h_tc, scored) < 1.0  # measured ~0.25 m (WLS ~3 m)
    fix = kart["tc"][-1]
    assert (
        fix.n_sats >= 6
        and np.isfinite(fix.pdop)
        and fix.clock_bias_m == pytest.approx(run.clock_m[-1], abs=2.0)
    )


def test_position_nees_is_within_the_95_percent_chi_square_bounds(kart):
    """Monte Carlo over 5 seeds (same scenario): per epoch the NEES of the position states averaged
    over the runs, ε̄ = (1/M) Σ e_iᵀ P_i⁻¹ e_i, is χ²(3M)/M distributed for a consistent filter.
    Checked: the time average of ε̄ lies within the two-sided 95 % bounds, and ≥ 85 % of the epochs
    (15 ≤ t < 30 s) do."""
    runs = [(kart["run"], kart["tc_cov"])]
    for seed in (2, 3, 4, 5):
        run = make_run(KART, 30.0, seed=seed)
        runs.append((run, _fixes_with_covariance(run)[1]))
    window = slice(150, 300)
    nees = np.array([_nees(run, fixes)[window] for run, fixes in runs])
    m = nees.shape[0]
    lo, hi = chi2.ppf(0.025, 3 * m) / m, chi2.ppf(0.975, 3 * m) / m
    mean_over_runs = nees.mean(axis=0)
    assert lo < mean_over_runs.mean() < hi
    assert np.mean((mean_over_runs > lo) & (mean_over_runs < hi)) >= 0.85


def _fixes_with_covariance(run):
    nav = build_tc(None, NAV)
    out = []
    for fix in nav.run(run.epochs, run.sensors):
        out.append((fix, nav.position_covariance_m2() if nav.initialised else None))
    return nav, out


def _nees(run, fixes):
    vals = np.full(len(fixes), np.nan)
    for k, (fix, P) in enumerate(fixes):
        if P is not None:
            e = run.truth_pos_m[k] - fix.ecef_m
            vals[k] = float(e @ np.linalg.solve(P, e))
    return vals


def test_gnss_outage_tc_ms_stays_available_while_wls_is_not():
    """Urban drive; from 30 to 55 s only two satellites remain (WLS needs four)."""
    a, b = 30.0, 55.0
    keep = {8, 10}

    def blocked(t_rel, prn, _el):
        return a <= t_rel < b and prn not in keep

    run = make_run(UrbanGridConfig(initial_dwell_s=5.0, block_m=60.0), 60.0, seed=3, blocked=blocked)
    t_rel = np.array([t for t, _ in run.epochs]) - T0_GPS_S
    outage, scored = (t_rel >= a) & (t_rel < b), t_rel >= SCORE_FROM_S
    h_w, v_w = horizontal_errors(run, wls_fixes(run))
    _, ms = _run_nav(build_tc_ms, run)
    h_ms, v_ms = horizontal_errors(run, ms)
    assert not v_w[outage].any() and v_w[~outage].all()
    assert v_ms.all()  # 100 % available through the outage
    assert hpe95(h_ms, outage) < 2.0  # measured ~0.3 m with odometer + NHC + visual
    assert hpe95(h_ms, scored) < hpe95(h_w, scored & ~outage)


def test_imu_biases_converge_on_a_manoeuvring_drive():
    """Urban grid with stops, scale-factor errors off (the 18-state model has no scale states);
    the filter starts with zero bias estimates (known heading, so no rest estimate)."""
    imu = ImuConfig(grade="consumer-mems", gyro_scale_factor_ppm=0.0, accel_scale_factor_ppm=0.0)
    sensors = SensorsConfig(imu=imu, odometer=OdometerConfig(), visual=VisualConfig())
    traj = UrbanGridConfig(initial_dwell_s=5.0, block_m=40.0, stop_every=2, stop_dwell_s=3.0)
    duration_s = 90.0
    run = make_run(traj, duration_s, seed=1, sensors=sensors, gnss_rate_hz=5.0)
    sim = ImuSimulator(run.trajectory, imu, T0_GPS_S, sensor_seed(1, 1))
    sim.rows(1, int(duration_s * imu.rate_hz))
    truth = sim.true_biases()
    cfg = {"initial_heading_deg": 90.0}  # first leg runs east
    nav, _ = _run_nav(build_tc_ms, run, cfg)
    prior = TcConfig()
    sig_g, sig_a = np.sqrt(np.diag(nav.kf.P[BG, BG])), np.sqrt(np.diag(nav.kf.P[BA, BA]))
    err_g, err_a = nav.bias_g - truth["gyro_bias_radps"], nav.bias_a - truth["accel_bias_mps2"]
    assert np.all(np.abs(err_g) < 3 * sig_g) and np.all(np.abs(err_a) < 3 * sig_a)
    assert np.all(sig_g < 0.5 * prior.gyro_bias_sigma_radps)
    assert np.linalg.norm(err_g) < 0.4 * np.linalg.norm(truth["gyro_bias_radps"])
    assert sig_a[2] < 0.3 * prior.accel_bias_sigma_mps2 and abs(err_a[2]) < 2e-3


# ---------------------------------------------------------------- GNSS measurement model (gnss_updates)
def _truth_obs(prn, t, pos, cn0=45.0):
    """Noise-free observation from gnss.orbit / gnss.atmosphere directly (the oracle)."""
    eph = NAV.select(prn, t)
    rng, sp, tau = geometric_range(eph, pos, t)
    dt_sv, _ = sat_clock(eph, t - tau)
    lat, lon, h = ecef_to_geodetic(pos)
    az, el = azimuth_elevation(sp, pos)
    atm = klobuchar_delay_m(NAV.iono_alpha, NAV.iono_beta, np.radians(lat), np.radians(lon), az, el, t)
    atm += saastamoinen_delay_m(np.radians(lat), h, el)
    return Observation(t, prn, float(rng - C_MPS * dt_sv + atm + 123.0), 0.0, 0.0, cn0, 1.0), float(
        np.degrees(el)
    )


def test_pseudorange_model_matches_the_orbit_oracle_and_applies_the_masks():
    t = T0_GPS_S + 30.0
    pos = geodetic_to_ecef(45.0625, 7.6622, 250.0)
    obs, els = zip(*(_truth_obs(p, t, pos) for p in range(1, 33) if _visible(p, t, pos)), strict=True)
    low = [o.prn for o, e in zip(obs, els, strict=True) if e < 10.0]
    obs = list(obs)
    obs[0] = Observation(t, obs[0].prn, obs[0].pseudorange_m, 0.0, 0.0, 30.0, 1.0)  # below 38 dB-Hz
    ins = InsState(t, pos, np.zeros(3), np.eye(3))
    blk = gnss_measurements(
        obs, ins, ClockState(123.0, 123.0, 0.0), SatelliteSource(NAV), GnssMeasurementConfig(), t
    )
    pr = [i for i, k in enumerate(blk.kinds) if k == "pr"]
    np.testing.assert_allclose(blk.innovation[pr], 0.0, atol=1e-3)  # model = oracle to < 1 mm
    assert "C/N0" in blk.excluded[obs[0].prn]
    assert all("elevation" in blk.excluded[p] for p in low)
    assert len(pr) == len(obs) - 1 - len(low) and len(pr) >= 5
    assert blk.r_var[pr[0]] == pytest.approx(0.25 + 3.0e4 * 10**-4.5)  # σ² = a + b·10^(−C/N0/10)


def _visible(prn, t, pos):
    try:
        eph = NAV.select(prn, t)
    except Exception:  # noqa: BLE001 - no healthy ephemeris
        return False
    return float(azimuth_elevation(geometric_range(eph, pos, t)[1], pos)[1]) > np.radians(2.0)


def test_orbit_cache_matches_the_exact_orbit():
    src = SatelliteSource(NAV)
    eph = NAV.select(8, T0_GPS_S)
    src.orbit(eph, 8, T0_GPS_S)
    for dt in (0.1, 0.37, 0.5):
        p, v, c, d = src.orbit(eph, 8, T0_GPS_S + dt)
        p0, v0 = sat_pos_vel(eph, T0_GPS_S + dt)
        c0, d0 = sat_clock(eph, T0_GPS_S + dt)
        assert np.linalg.norm(p - p0) < 1e-3 and np.linalg.norm(v - v0) < 1e-3
        assert abs(c - c0) * 3e8 < 1e-4 and abs(d - d0) * 3e8 < 1e-4


def test_navigator_is_deterministic(kart):
    run = kart["run"]
    nav = build_tc(None, NAV)
    again = list(nav.run(run.epochs[:200], run.sensors))
    assert all(np.array_equal(a.ecef_m, b.ecef_m) for a, b in zip(again, kart["tc"][:200], strict=True))


def test_receiver_clock_jump_is_absorbed(kart):
    """A 1 ms receiver clock step at 40 s (every pseudorange +299.79 km) must not break the filter."""
    run = kart["run"]
    step_m = C_MPS * 1e-3
    epochs = [
        (
            t,
            [
                Observation(
                    o.t_gps_s,
                    o.prn,
                    o.pseudorange_m + (step_m if t - T0_GPS_S >= 40.0 else 0.0),
                    o.doppler_hz,
                    0.0,
                    o.cn0_dbhz,
                    o.lock_time_s,
                )
                for o in obs
            ],
        )
        for t, obs in run.epochs
    ]
    nav = build_tc(None, NAV)
    fixes = list(nav.run(epochs, run.sensors))
    h, v = horizontal_errors(run, fixes)
    t_rel = np.array([t for t, _ in run.epochs]) - T0_GPS_S
    assert v.all() and hpe95(h, t_rel >= 41.0) < 1.0
    assert min(f.n_sats for f, tr in zip(fixes, t_rel, strict=True) if tr >= 41.0) >= 6  # pseudoranges used
    assert fixes[-1].clock_bias_m == pytest.approx(run.clock_m[-1] + step_m, abs=2.0)


def test_initialises_and_beats_wls_at_the_scalar_receivers_1_hz_rate():
    run = make_run(KART, 45.0, seed=4, gnss_rate_hz=1.0)
    h_w, _ = horizontal_errors(run, wls_fixes(run))
    nav, fixes = _run_nav(build_tc, run)
    h, v = horizontal_errors(run, fixes)
    scored = np.arange(len(h)) >= 15
    assert nav.initialised and v.all()
    assert hpe95(h, scored) <= hpe95(h_w, scored)


def test_lever_arm_row_and_galileo_clock_column():
    """The pseudorange H row with a lever arm matches the nonlinear change of the predicted range
    under an attitude error; a Galileo PRN (100 + n) observes the Galileo clock state."""
    t = T0_GPS_S + 30.0
    pos = geodetic_to_ecef(45.0625, 7.6622, 250.0)
    cfg = GnssMeasurementConfig(lever_arm_b_m=(1.0, 0.5, -1.2))
    C = np.eye(3)
    est = InsState(t, pos, np.zeros(3), C)
    psi = np.array([0.02, -0.03, 0.05])
    true = InsState(t, pos, np.zeros(3), so3_exp(psi) @ C)
    eph = NAV.select(8, t)
    src = SatelliteSource({8: eph, 108: eph})

    def pr_of(ins, prn):
        p, v = pos + ins.C_b_e @ np.array(cfg.lever_arm_b_m), np.zeros(3)
        return predict_satellites(src, [prn], t, p, v, ClockState(), cfg)[prn]

    pred = pr_of(est, 8)
    h_pr, _ = measurement_rows(pred, est, cfg)
    dx = np.zeros(N_STATES)
    dx[ATT] = psi
    assert pr_of(true, 8).pseudorange_m - pred.pseudorange_m == pytest.approx(float(h_pr @ dx), abs=2e-3)
    assert abs(float(h_pr @ dx)) > 0.02
    h_gal, _ = measurement_rows(pr_of(est, 108), est, cfg)
    assert h_gal[CLK_GAL] == 1.0 and h_gal[CLK_GPS] == 0.0 and h_pr[CLK_GPS] == 1.0


def _with_drift(epochs, drift_mps: float, t_ref_s: float):
    """Epochs with an extra receiver clock drift (pseudoranges + drift·(t − t_ref), Doppler shifted)."""
    return [
        (
            t,
            [
                Observation(
                    o.t_gps_s, o.prn, o.pseudorange_m + drift_mps * (t - t_ref_s),
                    o.doppler_hz - drift_mps / (C_MPS / 1575.42e6), 0.0, o.cn0_dbhz, o.lock_time_s,
                )
                for o in obs
            ],
        )
        for t, obs in epochs
    ]


def test_nominal_clock_bias_follows_the_drift_between_1_hz_epochs():
    """A TCXO drift of 0.05 ppm (15 m/s) moves every pseudorange by 15 m per 1-Hz epoch: the nominal
    clock bias must be propagated with the drift (not only its covariance), or each epoch's common
    15 m innovation is gated out / pulls the position."""
    run = make_run(KART, 45.0, seed=4, gnss_rate_hz=1.0)
    drift = 15.0
    epochs = _with_drift(run.epochs, drift, T0_GPS_S)
    nav = build_tc(None, NAV)
    fixes = list(nav.run(epochs, run.sensors))
    h, v = horizontal_errors(run, fixes)
    h_free, _ = horizontal_errors(run, list(build_tc(None, NAV).run(run.epochs, run.sensors)))
    scored = np.arange(len(h)) >= 15
    assert nav.initialised and v.all()
    # the drift is a clock state: the solution must not depend on it (the old code lost ~15 m/epoch)
    assert hpe95(h, scored) == pytest.approx(hpe95(h_free, scored), abs=0.05)
    assert np.max(np.abs(h - h_free)[scored]) < 0.1
    truth_bias = run.clock_m[-1] + drift * (epochs[-1][0] - T0_GPS_S)
    assert fixes[-1].clock_bias_m == pytest.approx(truth_bias, abs=2.0)
    assert fixes[-1].clock_drift_mps == pytest.approx(run.drift_mps[-1] + drift, abs=0.2)
    assert min(f.n_sats for f, s in zip(fixes, scored, strict=True) if s) >= 6  # no pseudorange gated


def test_clock_steering_shifts_the_nominal_bias():
    """A receiver clock steered by Δ after an epoch (the scalar receiver's own fix) shortens every
    later pseudorange by Δ: ``shift_clock(−Δ)`` keeps the filter on them."""
    run = make_run(KART, 40.0, seed=4, gnss_rate_hz=1.0)
    steer_m = 30.0  # steered by 30 m after every epoch from t = 20 s on
    nav = build_tc(None, NAV)
    fixes, applied = [], 0.0
    sensors = iter(run.sensors)
    for t, obs in run.epochs:
        shifted = [
            Observation(o.t_gps_s, o.prn, o.pseudorange_m - applied, o.doppler_hz, 0.0, o.cn0_dbhz,
                        o.lock_time_s)
            for o in obs
        ]
        fixes += list(nav.run([(t, shifted)], sensors))
        if t - T0_GPS_S >= 20.0:
            nav.shift_clock(-steer_m)
            applied += steer_m
    h, v = horizontal_errors(run, fixes)
    assert v.all() and hpe95(h, np.arange(len(h)) >= 21) < 1.0
    assert fixes[-1].clock_bias_m == pytest.approx(run.clock_m[-1] - applied + steer_m, abs=2.0)
