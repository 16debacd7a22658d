"""Front-end filter C/N0 loss (iq_frontend.ca_filter_loss_db, the truth's cn0_filtered_dbhz)
against independent oracles:

* time domain: for a code point-sampled at fs the autocorrelation is the sampled triangle
  r[k] = max(0, 1 − |k|·R_c/fs) (R_c = 1.023 MHz, IS-GPS-200 §3.3.1.1), so the correlator's
  gain is Σ h[k]·r[k]·cos(2π f_IF k/fs) and its noise Σ (h⋆h)[k]·r[k]·cos(2π f_IF k/fs): finite
  sums, no frequency grid, no sinc² images;
* brick wall: the power fraction of sinc² within ±B/2 in closed form,
  ∫₀ˣ sinc²u du = Si(2πx)/π − sin²(πx)/(π²x), which a long FIR must approach (with the images
  at k·fs when fs is low, without them when fs ≫ B);
* the exact line spectrum (DFT) of real PRN codes sampled at 4000 samples per ms;
* the synthesized signal itself: noise-free IQ correlated with the truth replica, the noise
  variance of the correlator computed exactly from the taps."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import sici
from test_iq import _replica, generator

from replaybench.core.constants import CA_CHIP_RATE_HZ, CA_CODE_LENGTH
from replaybench.core.errors import ConfigError
from replaybench.core.sampleformat import decode_samples
from replaybench.dsp.codes import ca_code
from replaybench.synth.iq_frontend import ca_filter_loss_db, ca_sampled_psd, frontend_taps

RC = CA_CHIP_RATE_HZ


def loss_time_domain_db(taps, fs_hz: float, f_if_hz: float = 0.0) -> float:
    h = np.asarray(taps, dtype=float)
    half = (h.size - 1) // 2

    def r(k):
        return np.maximum(0.0, 1.0 - np.abs(k) * RC / fs_hz) * np.cos(2 * np.pi * f_if_hz * k / fs_hz)

    gain = np.sum(h * r(np.arange(-half, half + 1)))
    hh = np.convolve(h, h[::-1])
    noise = np.sum(hh * r(np.arange(hh.size) - (hh.size - 1) // 2))
    return float(-10 * np.log10(gain**2 / noise))


def _sinc2_integral(x):
    """∫₀ˣ sinc²(u) du (odd in x)."""
    x = np.asarray(x, dtype=float)
    ax = np.maximum(np.abs(x), 1e-300)
    si, _ = sici(2 * np.pi * ax)
    return np.sign(x) * (si / np.pi - np.sin(np.pi * ax) ** 2 / (np.pi**2 * ax))


def brick_wall_loss_db(bandwidth_hz: float, fs_hz: float | None = None, n_images: int = 20000) -> float:
    """−10·log10 of the sinc² power within ±B/2; with fs, also the images at k·fs that sampling
    folds into the band."""
    k = np.zeros(1) if fs_hz is None else np.arange(-n_images, n_images + 1) * fs_hz
    half = bandwidth_hz / 2
    frac = np.sum(_sinc2_integral((half - k) / RC) - _sinc2_integral((-half - k) / RC))
    return float(-10 * np.log10(frac))


def loss_line_spectrum_db(taps, prn: int, n: int = 4000) -> float:
    """The same loss from the DFT of PRN ``prn`` sampled at n samples per 1 ms code period."""
    code = ca_code(prn)[np.floor(np.arange(n) * CA_CODE_LENGTH / n).astype(np.int64)]
    spec = np.abs(np.fft.fft(code)) ** 2
    h = np.asarray(taps, dtype=float)
    lag = np.arange(h.size) - (h.size - 1) // 2
    resp = np.real(np.exp(-2j * np.pi * np.fft.fftfreq(n)[:, None] * lag[None, :]) @ h)
    return float(-10 * np.log10(np.sum(resp * spec) ** 2 / (np.sum(resp**2 * spec) * np.sum(spec))))


@pytest.mark.parametrize(("fs", "bw", "n_taps", "f_if", "real"), [
    (4e6, 2.5e6, 15, 0.0, False),
    (4e6, 2.1e6, 15, 0.0, False),
    (8e6, 4e6, 15, 0.0, False),
    (4e6, 2.5e6, 255, 0.0, False),
    (4e6, 3e6, 15, 2.5e5, False),  # complex IF: signal off the filter centre
    (12e6, 2.5e6, 15, 3e6, True),  # real IF: band-pass taps
    (16e6, 2.5e6, 255, 4.092e6, True),
])
def test_loss_matches_time_domain_sums(fs, bw, n_taps, f_if, real):
    taps = frontend_taps(fs, bw, n_taps, real_if_hz=f_if if real else None)
    assert ca_filter_loss_db(taps, fs, f_if) == pytest.approx(loss_time_domain_db(taps, fs, f_if), abs=1e-3)


def test_long_fir_approaches_brick_wall_with_images():
    # 4 Msps: sinc² images at ±4 MHz fold into ±1.25 MHz (0.42 → 0.30 dB for an ideal filter)
    taps = frontend_taps(4e6, 2.5e6, 2001)
    oracle = brick_wall_loss_db(2.5e6, 4e6)
    assert oracle == pytest.approx(0.297, abs=0.002)
    assert ca_filter_loss_db(taps, 4e6, n_grid=16384) == pytest.approx(oracle, abs=0.002)


def test_long_fir_at_high_rate_approaches_closed_form_sinc2_fraction():
    oracle = brick_wall_loss_db(2.5e6)  # no images
    assert oracle == pytest.approx(0.4205, abs=1e-3)  # 90.76 % of the C/A power within ±1.25 MHz
    taps = frontend_taps(64e6, 2.5e6, 4001)
    assert ca_filter_loss_db(taps, 64e6, n_grid=32768) == pytest.approx(oracle, abs=0.005)


def test_loss_matches_prn_line_spectra():
    """A real Gold code is not a random one: its own line spectrum moves the loss by up to
    ±0.02 dB (PRN 8, 22 vs 7, 15, 17, 21, 24); the sinc² model is the mean over the PRNs."""
    taps = frontend_taps(4e6, 2.5e6, 15)
    model = ca_filter_loss_db(taps, 4e6)
    per_prn = np.array([loss_line_spectrum_db(taps, prn) for prn in range(1, 33)])
    assert np.mean(per_prn) == pytest.approx(model, abs=0.005)
    assert np.max(np.abs(per_prn - model)) < 0.025


def test_synthesizer_front_end_values():
    """The 15-tap Hamming front ends of the scenarios: softer than a brick wall (less loss: the
    noise outside the nominal band is filtered too)."""
    assert ca_filter_loss_db(frontend_taps(4e6, 2.5e6, 15), 4e6) == pytest.approx(0.229, abs=0.005)
    assert ca_filter_loss_db(frontend_taps(4e6, 2.1e6, 15), 4e6) == pytest.approx(0.315, abs=0.01)
    assert ca_filter_loss_db(frontend_taps(8e6, 4e6, 15), 8e6) == pytest.approx(0.156, abs=0.005)
    assert ca_filter_loss_db(np.ones(1), 4e6) == pytest.approx(0.0, abs=1e-9)


def test_sampled_psd_has_unit_power_and_sinc2_shape():
    fs = 4e6
    f = (np.arange(4096) + 0.5) / 4096 * fs - fs / 2
    psd = ca_sampled_psd(f, fs)
    assert np.sum(psd) * fs / 4096 == pytest.approx(1.0, abs=2e-4)
    # far above fs the images are negligible: plain (1/R_c)·sinc²
    assert ca_sampled_psd(np.array([0.3e6]), 1e9)[0] == pytest.approx(np.sinc(0.3e6 / RC) ** 2 / RC, rel=1e-3)


def test_bad_taps_rejected():
    with pytest.raises(ConfigError, match="odd-length"):
        ca_filter_loss_db(np.ones(4), 4e6)
    with pytest.raises(ConfigError, match="n_grid"):
        ca_filter_loss_db(np.ones(15), 4e6, n_grid=32)


def _noise_free_cn0_dbhz(bandwidth_hz, prn=13, n_blocks=4):
    """Post-correlation C/N0 of the noise-free synthesized signal in the first 1 ms of each block
    (where the truth row is exact): |P|² over the variance that the scenario's thermal noise
    (σ² = 2 per complex sample, filtered, AGC gain) would give with the same replica."""
    signals = {"noise": False, "nav_data": False, "prns": [prn], "cn0_overrides_dbhz": {prn: 45.0}}
    frontend = {"sample_format": "cf32", "bandwidth_hz": bandwidth_hz}
    gen = generator(duration_s=0.1 * n_blocks, frontend=frontend, signals=signals,
                    clock={"h0": 0.0, "h_2": 0.0})
    h = gen.taps.astype(float)
    got, rows = [], []
    for b in range(n_blocks):
        blk = gen.block(b)
        x = decode_samples(blk.raw, "cf32")[:4000]
        rep = _replica(prn, blk.truth[0], 4000)
        var = 2.0 * gen.quantizer.gain**2 * np.sum(np.abs(np.convolve(rep, h[::-1])) ** 2)
        got.append(10 * np.log10(abs(np.vdot(rep, x)) ** 2 / var / 1e-3))
        rows.append(blk.truth[0])
    return float(np.mean(got)), rows, gen


def test_truth_filtered_cn0_matches_synthesized_signal():
    unfilt, rows_u, gen_u = _noise_free_cn0_dbhz(None)
    filt, rows_f, gen_f = _noise_free_cn0_dbhz(2.5e6)
    assert gen_u.filter_loss_db == 0.0
    assert gen_f.filter_loss_db == pytest.approx(ca_filter_loss_db(gen_f.taps, 4e6))
    for u, f in zip(rows_u, rows_f, strict=True):
        assert u["cn0_dbhz"] == f["cn0_dbhz"] == pytest.approx(45.0)
        assert u["cn0_filtered_dbhz"] == u["cn0_dbhz"]
        assert f["cn0_filtered_dbhz"] == pytest.approx(f["cn0_dbhz"] - gen_f.filter_loss_db, abs=1e-12)
    # the code-table interpolation (docs/synthesis.md) costs ~0.09 dB with or without the filter
    assert -0.15 < unfilt - 45.0 < 0.0
    assert -0.15 < filt - rows_f[0]["cn0_filtered_dbhz"] < 0.0
    # what the filter takes is the computed loss (a brick wall's 0.42 dB would be 0.2 dB off)
    assert unfilt - filt == pytest.approx(gen_f.filter_loss_db, abs=0.05)
