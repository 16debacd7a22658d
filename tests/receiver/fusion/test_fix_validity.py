"""Fix validity of the fused solutions (TcNavigator.fix_validity) and the measured phase-error
variance of a tracking loop (vector.measured_loop_phase_variance_rad2,
vector.differenced_phase_variance_rad2).

A free-inertial solution is a fix only for ``max_inertial_coast_s`` after the last accepted GNSS
update; odometer / visual aiding keeps the multi-sensor solution valid while its σ_h is small.
The loop-variance estimators are checked against the closed-form thermal jitter (a simulated
first-order phase loop; 1-ms outputs on an oscillator phase random walk)."""

import numpy as np
import pytest
from fusion_sim import NAV, T0_GPS_S, make_run

from replaybench.core.constants import F_L1_HZ
from replaybench.core.errors import ConfigError
from replaybench.receiver.fusion.tc import build_tc, build_tc_ms
from replaybench.receiver.fusion.vector import (
    ChannelResidual,
    VectorConfig,
    VectorTracker,
    build_utc,
    differenced_phase_variance_rad2,
    measured_loop_phase_variance_rad2,
    pll_phase_variance_rad2,
)
from replaybench.synth.trajectory import UrbanGridConfig

OUT_A_S, OUT_B_S = 30.0, 45.0  # every satellite blocked in [a, b)


@pytest.fixture(scope="module")
def outage_run():
    def blocked(t_rel, _prn, _el):
        return OUT_A_S <= t_rel < OUT_B_S

    run = make_run(UrbanGridConfig(initial_dwell_s=5.0, block_m=60.0), 60.0, seed=3, gnss_rate_hz=1.0,
                   blocked=blocked)
    t_rel = np.array([t for t, _ in run.epochs]) - T0_GPS_S
    return run, t_rel


def _run(builder, run, config=None):
    nav = builder(config, NAV)
    for topic, rows in run.sensors:
        nav.add_sensor(topic, rows)
    fixes, reasons = [], []
    for t, obs in run.epochs:
        fixes.append(nav.process_epoch(t, obs))
        reasons.append(nav.invalid_reason if nav.initialised else "")
    return nav, fixes, reasons


def test_free_inertial_coasting_is_a_fix_for_one_epoch_only(outage_run):
    run, t_rel = outage_run
    nav, fixes, reasons = _run(build_tc, run)
    valid = np.array([f.valid for f in fixes])
    coast = nav.cfg.max_inertial_coast_s
    assert coast == 1.5
    # last GNSS update at a − 1 s: the epoch at a is 1 s of coasting (valid), later ones are not
    lost = (t_rel > OUT_A_S - 1.0 + coast + 1e-6) & (t_rel < OUT_B_S)
    assert lost.sum() == 14 and not valid[lost].any()
    for k in np.flatnonzero(lost):
        want = f"inertial coasting {t_rel[k] - (OUT_A_S - 1.0):.1f} s without GNSS"
        assert reasons[k] == want  # (σ_h stays below 25 m over these 15 s)
    assert valid[(t_rel >= 10.0) & ~lost].all()  # before, at the first coasting epoch, and after


def test_sigma_only_validity_is_the_old_behaviour(outage_run):
    run, t_rel = outage_run
    _, fixes, _ = _run(build_tc, run, {"max_inertial_coast_s": 100.0})
    valid = np.array([f.valid for f in fixes])
    assert valid[t_rel >= 10.0].all()  # 15 s of coasting stays below σ_h 25 m


def test_odometer_and_visual_aiding_keep_the_multisensor_fix_valid(outage_run):
    run, t_rel = outage_run
    nav, fixes, _ = _run(build_tc_ms, run)
    assert all(f.valid for f, t in zip(fixes, t_rel, strict=True) if t >= 10.0)
    # without the speed-observing aiding the same navigator coasts like tc (NHC alone is not enough)
    _, fixes, reasons = _run(build_tc_ms, run, {"use_odometer": False, "use_visual": False,
                                                 "use_zero_velocity": False})
    valid = np.array([f.valid for f in fixes])
    lost = (t_rel > OUT_A_S + 0.5) & (t_rel < OUT_B_S)
    assert not valid[lost].any()
    assert all("and without odometer/visual aiding" in reasons[k] for k in np.flatnonzero(lost))


def test_validity_settings_are_checked():
    with pytest.raises(ConfigError, match="max_inertial_coast_s"):
        build_tc({"max_inertial_coast_s": -1.0}, NAV)
    with pytest.raises(ConfigError, match="max_aiding_age_s"):
        build_tc_ms({"max_aiding_age_s": -0.5}, NAV)


def _first_order_loop(rng, n, gain, sigma_n_rad, offset_rad=0.0):
    """Discriminator outputs d = e + n of a discrete first-order phase loop e ← e − K·d (+ a
    constant phase error ``offset_rad`` left by an uncompensated frequency)."""
    e, out = 0.0, np.empty(n)
    noise = rng.normal(0.0, sigma_n_rad, n)
    for k in range(n):
        out[k] = e + offset_rad + noise[k]
        e -= gain * (e + noise[k])
    return out


def test_measured_loop_variance_matches_the_thermal_jitter_of_the_loop():
    rng = np.random.default_rng(7)
    t_s, cn0 = 0.02, 31.0
    c = 10 ** (cn0 / 10)
    sigma2_n = 1 / (2 * t_s * c) * (1 + 1 / (2 * t_s * c))  # one Costas output (vector.py docstring)
    gain = 0.4
    bn_hz = gain / (2 * t_s * (2 - gain))  # noise bandwidth of the discrete first-order loop
    d = _first_order_loop(rng, 40000, gain, np.sqrt(sigma2_n))
    closed_form = float(pll_phase_variance_rad2(cn0, bn_hz, t_s))
    assert measured_loop_phase_variance_rad2(d, bn_hz, t_s) == pytest.approx(closed_form, rel=0.03)
    # a static phase error counts in full; the raw discriminator variance is not the loop's jitter
    d_off = _first_order_loop(rng, 40000, gain, np.sqrt(sigma2_n), offset_rad=0.1)
    assert measured_loop_phase_variance_rad2(d_off, bn_hz, t_s) == pytest.approx(closed_form + 0.01, rel=0.03)
    assert np.var(d) == pytest.approx(sigma2_n * (1 + 2 * bn_hz * t_s), rel=0.03)
    assert np.isnan(measured_loop_phase_variance_rad2(d[:1], bn_hz, t_s))


def test_differenced_variance_is_the_thermal_jitter_and_ignores_an_oscillator_phase_walk():
    """1-ms Costas outputs = a receiver-oscillator phase random walk (white FM h0 = 2e-20 at L1:
    q = (2π f_L1)²·h0/2 ≈ 0.98 rad²/s, 0.14 rad per 20 ms, the synthesizer's TCXO) + white noise at
    35 dB-Hz: the estimate is the thermal formula (B_n/c)(1 + 1/(2T c)) at T = 1 ms, with or without
    the walk, while the raw output variance is dominated by the walk."""
    rng = np.random.default_rng(11)
    t_s, cn0, bn_hz, n = 1e-3, 35.0, 10.0, 40000
    c = 10 ** (cn0 / 10)
    sigma2_n = 1 / (2 * t_s * c) * (1 + 1 / (2 * t_s * c))
    q_rad2ps = (2 * np.pi * F_L1_HZ) ** 2 * 2.0e-20 / 2
    assert q_rad2ps == pytest.approx(0.98, rel=0.01)
    noise = rng.normal(0.0, np.sqrt(sigma2_n), n)
    walk = np.cumsum(rng.normal(0.0, np.sqrt(q_rad2ps * t_s), n))
    closed_form = float(pll_phase_variance_rad2(cn0, bn_hz, t_s))
    quiet = differenced_phase_variance_rad2(np.diff(noise), bn_hz, t_s)
    walking = differenced_phase_variance_rad2(np.diff(noise + walk), bn_hz, t_s)
    assert quiet == pytest.approx(closed_form, rel=0.03)
    assert walking == pytest.approx(quiet, rel=0.01)
    assert np.var(noise + walk) > 10 * sigma2_n  # what a total-variance estimate would see
    assert np.isnan(differenced_phase_variance_rad2(np.array([0.1]), bn_hz, t_s))


def test_phase_variance_source_selects_measured_or_cn0(outage_run):
    assert VectorConfig().phase_variance_source == "cn0"
    with pytest.raises(ConfigError, match="vector.phase_variance_source"):
        build_utc({"vector": {"phase_variance_source": "magic"}}, NAV)
    run, _ = outage_run
    nav = build_tc(None, NAV)
    for topic, rows in run.sensors:
        nav.add_sensor(topic, rows)
    for t, obs in run.epochs[:15]:
        nav.process_epoch(t, obs)
    assert nav.initialised
    t = run.epochs[14][0]
    # a strong channel (45 dB-Hz) whose loop measured a phase-error variance above the threshold
    r = ChannelResidual(0.0, 0.0, 45.0, 0.02, phase_error_var_rad2=0.05)
    excluded = {}
    for source in ("cn0", "loop", "loop-total"):
        vt = VectorTracker(nav, VectorConfig(phase_variance_source=source))
        vt.start_channel(1, 2.0e7, t)
        vt.update(t, {1: r})
        excluded[source] = vt.channels[1].excluded
        assert float(pll_phase_variance_rad2(45.0, 15.0, 0.02)) < vt.phase_variance_threshold_rad2 < 0.05
    assert excluded == {"cn0": False, "loop": True, "loop-total": True}
