"""Static parts of the IQ generator: sampled code tables, the Gaussian table, the front-end
filter and the AGC/quantizer settings.

Amplitude and noise (REFERENCE.md, noise and C/N0): the complex thermal noise before the
front-end filter has σ² = 2 per complex sample (σ = 1 per component), so N0 = 2/fs, and a
satellite received with C/N0 = c (linear) has complex amplitude A = sqrt(c·N0) = sqrt(2c/fs).
The front-end filter has unit gain at DC, so the in-band N0 is unchanged; the satellite loses
the part of its power outside the band: a correlator with an unfiltered replica measures a C/N0
lower by ca_filter_loss_db (0.23 dB for 2.5 MHz, 15 taps, 4 Msps), the /gnss/truth column
cn0_filtered_dbhz. The AGC then scales the filtered noise to a fixed fraction of full scale:

* ≥ 8-bit formats: σ_filtered = (2^(b−1) − 1)/full_scale_sigma LSB per component, rounding to
  the nearest integer, clipping at ±(2^(b−1) − 1) (ci16: σ = 8191.75, ci8: σ = 31.75 LSB);
* cpacked2: mid-rise 2-bit codes floor(y/Δ) ∈ {−2, −1, 0, 1} (levels 2k+1, ±1 and ±3) with the
  optimum step Δ = 1.0·σ (replaybench.dsp.quantize.optimum_step_sigma);
* cf32: σ_filtered = 1 (no quantization).

Real IF formats (i8, i16, packed2): the real signal √2·Re(s) (same power A² as the complex
one) plus real noise of σ = 1 per sample, whose one-sided density N0 = 2σ²/fs is again 2/fs,
so the same amplitude gives the same C/N0; the AGC rules above apply to the single component.

The quantization itself (and its loss, from replaybench.dsp.quantize) is part of the signal."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import firwin, freqz
from scipy.special import ndtri

from replaybench.core.constants import CA_CHIP_RATE_HZ, CA_CODE_LENGTH
from replaybench.core.errors import ConfigError
from replaybench.dsp.codes import ca_code
from replaybench.dsp.quantize import optimum_step_sigma

__all__ = ["SUBSAMPLE_Q", "code_tables", "gauss_table", "frontend_taps", "Quantizer", "quantizer_for",
           "filter_power_gain", "ca_sampled_psd", "ca_filter_loss_db"]

SUBSAMPLE_Q = 8  # code-table rows per sample (linear interpolation between rows)


def code_tables(prns, samples_per_ms: int, q: int = SUBSAMPLE_Q) -> np.ndarray:
    """int8 (T, q+1, N) tables: tab[t, d, i] = C/A chip floor((i + d/q)·1023/N) of prns[t]
    (±1), N = samples per code period. Row q equals row 0 advanced by one sample."""
    n = int(samples_per_ms)
    if n * 1.0 < CA_CODE_LENGTH:
        raise ConfigError(f"{n} samples per ms is below the C/A chip rate (1023 chips per ms)")
    offs = np.arange(q + 1)[:, None] / q + np.arange(n)[None, :]
    chip = np.floor(offs * (CA_CODE_LENGTH / n) + 1e-9).astype(np.int64) % CA_CODE_LENGTH
    out = np.empty((len(prns), q + 1, n), dtype=np.int8)
    for t, prn in enumerate(prns):
        out[t] = ca_code(int(prn)).astype(np.int8)[chip]
    return out


def gauss_table(size: int = 16384) -> np.ndarray:
    """Equiprobable standard-normal values Φ⁻¹((i + 1/2)/size), rescaled to unit variance
    (float32, sorted): indexed by 14 random bits it gives N(0, 1) samples truncated at ±4.0σ
    (the ≥ 8-bit AGC clips at 4σ anyway); 64 kB, so it stays in L2 next to the code tables."""
    if size < 2 or size > 65536 or size & (size - 1):
        raise ConfigError(f"gauss table size must be a power of two in [2, 65536], got {size}")
    t = ndtri((np.arange(size) + 0.5) / size)
    return (t / np.sqrt(np.mean(t * t))).astype(np.float32)


def frontend_taps(sample_rate_hz: float, bandwidth_hz: float | None, n_taps: int,
                  real_if_hz: float | None = None) -> np.ndarray:
    """Zero-phase low-pass FIR (Hamming window, unit DC gain, exactly symmetric) of two-sided
    bandwidth ``bandwidth_hz`` as float32 (L,), L odd; [1.0] when there is no filter. With
    ``real_if_hz`` the low-pass is shifted to a band-pass of unit gain at ±real_if_hz."""
    if bandwidth_hz is None or bandwidth_hz >= sample_rate_hz or n_taps == 1:
        return np.ones(1, dtype=np.float32)
    h = firwin(n_taps, bandwidth_hz / 2.0, fs=sample_rate_hz)
    h = 0.5 * (h + h[::-1])  # exactly symmetric (the kernel folds the taps)
    h = h / h.sum()
    if real_if_hz is not None:  # real IF: band-pass of unit gain at ±IF (still symmetric)
        n = np.arange(h.size) - (h.size - 1) // 2
        osc = np.cos(2.0 * np.pi * real_if_hz * n / sample_rate_hz)
        h = 2.0 * h * osc
        h = h / np.sum(h * osc)  # exactly unit gain at the IF
    return h.astype(np.float32)


def filter_power_gain(taps: np.ndarray) -> float:
    """Σh²: white-noise power gain of the filter."""
    return float(np.sum(np.asarray(taps, dtype=np.float64) ** 2))


_N_GRID = 4096  # frequency points over one sample-rate period (the integrand is a trig polynomial)
_N_ALIAS = 256  # sinc² images summed on each side of the Nyquist band


def ca_sampled_psd(f_hz: np.ndarray, sample_rate_hz: float, n_alias: int = _N_ALIAS) -> np.ndarray:
    """Power spectral density [1/Hz] of the C/A code point-sampled at ``sample_rate_hz``, as the
    code tables do: the chip-rate sinc² of a random ±1 code, (1/R_c)·sinc²(f/R_c) with
    R_c = 1.023 MHz (IS-GPS-200 §3.3.1.1), folded into the sample-rate band (images f − k·fs,
    |k| ≤ n_alias). Its integral over one period is 1 (unit sample power) up to the omitted
    images (~R_c/(π²·n_alias·fs))."""
    f = np.asarray(f_hz, dtype=float)
    k = np.arange(-n_alias, n_alias + 1, dtype=float) * float(sample_rate_hz)
    out = np.zeros(f.shape)
    for shift in k:  # one image at a time: (F,) temporaries only
        out += np.sinc((f - shift) / CA_CHIP_RATE_HZ) ** 2
    return out / CA_CHIP_RATE_HZ


def ca_filter_loss_db(taps: np.ndarray, sample_rate_hz: float, signal_freq_hz: float = 0.0,
                      n_grid: int = _N_GRID) -> float:
    """C/N0 loss [dB] of the front-end filter for a C/A signal centred at ``signal_freq_hz``
    (the IF) that a correlator measures with an unfiltered replica:

        L = −10·log10[ (∫ H·S df)² / (∫ H²·S df · ∫ S df) ]

    over one sample-rate period, H the zero-phase response of ``taps`` (scipy.signal.freqz on
    a uniform grid of ``n_grid`` points), S = ca_sampled_psd(f − signal_freq_hz): the filtered
    prompt keeps ∫ H·S of the amplitude, the filtered white noise correlated with the replica
    has variance ∝ ∫ H²·S. For an ideal (brick-wall) filter this is the power fraction of S in
    the band; a gentle roll-off loses less, since the noise is filtered too. The quantizer is not
    included (its loss: replaybench.dsp.quantize.quantization_loss_db)."""
    h = np.asarray(taps, dtype=np.float64)
    if h.ndim != 1 or h.size % 2 == 0:
        raise ConfigError(f"front-end taps must be a 1-D odd-length (zero-phase) filter, got shape {h.shape}")
    if n_grid < 4 * h.size:
        raise ConfigError(f"n_grid must be at least 4 × the number of taps ({4 * h.size}), got {n_grid}")
    fs = float(sample_rate_hz)
    f = (np.arange(n_grid) + 0.5) / n_grid * fs - fs / 2.0  # midpoints: exact for trig polynomials
    _, resp = freqz(h, 1.0, worN=f, fs=fs)
    half = (h.size - 1) // 2
    resp = np.real(resp * np.exp(2j * np.pi * f * half / fs))  # remove the linear phase of the causal form
    psd = ca_sampled_psd(f - signal_freq_hz, fs)
    gain = np.sum(resp * psd)  # the common grid step cancels in the ratio
    noise = np.sum(resp**2 * psd)
    return float(-10.0 * np.log10(gain**2 / (noise * np.sum(psd))))


@dataclass(frozen=True, slots=True)
class Quantizer:
    """Output stage: gain (filtered noise σ → output units), mode (0 float, 1 round, 2 floor),
    clip range and the numpy dtype of the interleaved output."""

    gain: float
    mode: int
    lo: float
    hi: float
    dtype: str
    sigma_out: float  # σ of the filtered noise per component in output units (LSB or codes)


def quantizer_for(sample_format: str, bits: int, full_scale_sigma: float, sigma_filtered: float) -> Quantizer:
    """AGC and quantizer of the module docstring for a noise σ per component ``sigma_filtered``."""
    if sample_format == "cf32":
        return Quantizer(1.0 / sigma_filtered, 0, 0.0, 0.0, "float32", 1.0)
    if sample_format in ("cpacked2", "packed2"):
        step = optimum_step_sigma(2)
        return Quantizer(1.0 / (step * sigma_filtered), 2, -2.0, 1.0, "int8", 1.0 / step)
    if sample_format not in ("ci8", "ci16", "i8", "i16"):
        raise ConfigError(f"the synthesizer cannot write {sample_format!r}")
    full = float(2 ** (bits - 1) - 1)
    target = full / full_scale_sigma
    dtype = "int8" if sample_format in ("ci8", "i8") else "int16"
    return Quantizer(target / sigma_filtered, 1, -full, full, dtype, target)
