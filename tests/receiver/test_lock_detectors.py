"""C/N0 estimators on simulated 1-ms prompts with data bits, noise and residual carrier motion."""

import numpy as np
import pytest

from replaybench.receiver.tracking.lock_detectors import (
    aligned_lock_indicator,
    m2m4_cn0_dbhz,
    nwpr_cn0_dbhz,
    tracking_cn0_dbhz,
)


def prompts(cn0_dbhz, n_ms=2000, f_resid_hz=0.0, seed=0):
    """1-ms prompts: amplitude for C/N0 with unit noise per component, 50 bps bits, phase ramp."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_ms) * 1e-3
    snr = 10 ** (cn0_dbhz / 10) * 1e-3  # C·T/N0
    amp = np.sqrt(2.0 * snr)  # complex noise variance 2 → per-component 1
    bits = np.repeat(rng.choice([-1.0, 1.0], n_ms // 20 + 1), 20)[:n_ms]
    phase = 2 * np.pi * f_resid_hz * t + 0.3
    p = amp * bits * np.exp(1j * phase) + rng.normal(size=n_ms) + 1j * rng.normal(size=n_ms)
    return p.real, p.imag


@pytest.mark.parametrize("cn0", [30.0, 35.0, 40.0, 45.0, 50.0])
def test_tracking_estimate_within_1db_with_phase_motion(cn0):
    errs = [tracking_cn0_dbhz(*prompts(cn0, f_resid_hz=1.0, seed=s), m=20) - cn0 for s in range(5)]
    assert abs(np.mean(errs)) < 1.0, errs


def test_nwpr_alone_loses_at_high_cn0_with_phase_motion():
    # the reason for the hybrid: a 3 Hz residual (22° per 20 ms) costs NWPR several dB at 50 dB-Hz
    pi, pq = prompts(50.0, f_resid_hz=3.0)
    assert nwpr_cn0_dbhz(pi, pq, 20) < 48.0
    assert abs(m2m4_cn0_dbhz(pi, pq) - 50.0) < 0.5


def test_nwpr_at_low_cn0_is_used():
    pi, pq = prompts(28.0, n_ms=4000, seed=3)
    est = tracking_cn0_dbhz(pi, pq, 20)
    assert abs(est - 28.0) < 1.5 and est == nwpr_cn0_dbhz(pi, pq, 20)


def test_aligned_lock_indicator_reads_zero_on_noise_and_the_closed_form_when_locked():
    rng = np.random.default_rng(7)
    noise = rng.normal(size=(2, 20_000))
    assert abs(aligned_lock_indicator(noise[0], noise[1], 20)) < 0.05
    # 25 dB-Hz with the 0.3 rad phase offset of prompts(): 2·C·T/N0 = 12.6 over 20 ms against unit
    # noise per component, E[NBD]/E[NBP] = cos(0.6)·12.6/(12.6 + 2)
    pi, pq = prompts(25.0, n_ms=20_000, seed=4)
    snr2 = 2 * 10 ** 2.5 * 0.02
    assert aligned_lock_indicator(pi, pq, 20) == pytest.approx(np.cos(0.6) * snr2 / (snr2 + 2), abs=0.03)
    # a further quarter cycle of phase error flips the sign
    assert aligned_lock_indicator(-pq, pi, 20) == pytest.approx(-np.cos(0.6) * snr2 / (snr2 + 2), abs=0.03)

