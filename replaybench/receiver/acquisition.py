"""GPS L1 C/A acquisition: FFT parallel code-phase search with coherent integration T (1–10 ms),
K non-coherent sums, a CFAR threshold from the false-alarm probability, and fine Doppler.

Convention: the input is complex baseband; a satellite appears as code(n − τ)·exp(+j2π·f_D·t), so
``code_phase_samples`` is τ (the sample index where a code period starts, modulo one period)
and ``doppler_hz`` is f_D. Threshold (Kaplan & Hegarty §8.5 / Borre et al. §6): with white noise
each coherent cell |Y|² is exponential with mean σ² (σ² estimated from the grid mean), so
S = Σ_K |Y|² / σ² is Gamma(K, 1) = χ²(2K)/2. For an overall Pfa over M cells the per-cell
false alarm is 1 − (1 − Pfa)^(1/M), and the threshold is χ²⁻¹(1 − p_cell; 2K)/2. Real captures
with spurs get a moment-matched Gamma(K_eff, θ) noise model instead (see ``search_prn``)."""

from __future__ import annotations

import functools
import logging
import math
from dataclasses import dataclass

import numpy as np
from scipy import fft as sp_fft
from scipy.special import gammainccinv

from replaybench.core.constants import C_MPS, CA_CHIP_RATE_HZ, F_L1_HZ
from replaybench.core.errors import ConfigError, InputFormatError
from replaybench.core.frames import azimuth_elevation
from replaybench.dsp.codes import sample_code
from replaybench.gnss.orbit import sat_pos_vel_clock
from replaybench.receiver.config import AcquisitionConfig, ReceiverConfig

__all__ = [
    "AcqResult",
    "doppler_bins_hz",
    "cfar_threshold",
    "search_prn",
    "acquire",
    "samples_needed",
    "predicted_doppler_hz",
    "predicted_elevation_rad",
    "SearchPlanner",
]

_LOG = logging.getLogger(__name__)
_SEARCH_PER_ATTEMPT = 8  # PRNs per re-acquisition attempt once the first full search is done


@dataclass(slots=True)
class AcqResult:
    """Outcome of the search for one PRN."""

    prn: int
    detected: bool
    doppler_hz: float  # fine Doppler estimate [Hz]
    code_phase_samples: int  # τ in [0, samples per code period)
    metric: float  # normalised peak S (Gamma(K,1) under noise)
    threshold: float  # CFAR threshold on the same scale
    peak_ratio: float  # highest / second highest peak (outside ±1 chip)
    cn0_dbhz: float  # rough estimate from the peak metric


def samples_needed(fs_hz: float, cfg: AcquisitionConfig) -> int:
    """Samples one search consumes (K·T ms plus one spare code period for the fine search)."""
    return int(round(fs_hz * 1e-3 * (cfg.coherent_ms * cfg.noncoherent_count + 1)))


def doppler_bins_hz(center_hz: float, half_width_hz: float, bin_hz: float) -> np.ndarray:
    """Doppler bin centres covering center ± half_width at spacing ``bin_hz``."""
    n = int(np.ceil(half_width_hz / bin_hz))
    return center_hz + bin_hz * np.arange(-n, n + 1)


def cfar_threshold(pfa: float, n_cells: int, k_noncoherent: float, scale: float = 1.0) -> float:
    """Threshold on S = Σ_K |Y|²/σ² for false-alarm probability ``pfa`` over ``n_cells`` cells.

    White noise: S ~ χ²(2K)/2. ``k_noncoherent`` may be an effective (non-integer) K and ``scale``
    a scale factor when the noise cells are moment-matched to Gamma(K_eff, scale) instead."""
    if not 0.0 < pfa < 1.0:
        raise ConfigError(f"acquisition.pfa must be in (0, 1), got {pfa}")
    p_cell = -np.expm1(np.log1p(-pfa) / n_cells)
    # χ²⁻¹(1 − p; 2K)/2 is the inverse upper regularised incomplete gamma function Q⁻¹(K, p)
    return float(scale * gammainccinv(k_noncoherent, p_cell))


def _noise_moments(grid: np.ndarray, tau: int, excl: int) -> tuple[float, float]:
    """Mean and variance of the noise cells: every Doppler row, code phases > ``excl`` from τ."""
    n = grid.shape[1]
    keep = np.ones(n, dtype=bool)
    keep[(tau + np.arange(-excl, excl + 1)) % n] = False
    cells = grid[:, keep]
    return float(cells.mean()), float(cells.var())


@functools.lru_cache(maxsize=64)
def _code_fft(prn: int, n: int, fs_hz: float) -> np.ndarray:
    """conj(FFT) of the sampled code; cached (same for every attempt) and read-only."""
    out = np.conj(np.fft.fft(sample_code(prn, n, fs_hz))).astype(np.complex64)
    out.setflags(write=False)
    return out


def _signal_ffts(x: np.ndarray, dopplers: np.ndarray, fs_hz: float, n_coh: int, k: int) -> np.ndarray:
    """FFT of each coherent segment after Doppler wipe-off, shape (n_dopp, K, n_coh).

    Every segment is wiped with the same phasor exp(−j2π f_D n/fs), n = 0 … n_coh − 1: the carrier
    phase at a segment's start is a constant factor of that segment, which |Y|² ignores."""
    seg = np.asarray(x[: n_coh * k], dtype=np.complex64).reshape(k, n_coh)
    t = np.arange(n_coh) / fs_hz
    out = np.empty((dopplers.size, k, n_coh), dtype=np.complex64)
    for i, fd in enumerate(dopplers):
        out[i] = sp_fft.fft(seg * np.exp(-2j * np.pi * fd * t).astype(np.complex64), axis=1)
    return out


def _peak_ratio(row: np.ndarray, idx: int, samples_per_chip: float) -> float:
    excl = int(np.ceil(samples_per_chip)) + 1
    n = row.size
    mask = np.ones(n, dtype=bool)
    mask[(idx + np.arange(-excl, excl + 1)) % n] = False
    second = row[mask].max() if mask.any() else 0.0
    return float(row[idx] / second) if second > 0 else float("inf")


def _fine_doppler(
    x: np.ndarray,
    prn: int,
    fs_hz: float,
    tau: int,
    coarse_hz: float,
    half_hz: float,
    step_hz: float,
    n_period: int,
) -> float:
    """Refine the Doppler: maximise Σ |5-ms coherent prompt|² over a fine grid around ``coarse_hz``.

    The code- and coarse-carrier-wiped samples are first summed over 1/8 ms chunks; a candidate's
    residual rotation (|f − coarse| ≤ ``half_hz``, a few hundred Hz at most) is applied at the chunk
    centres (≤ 0.05 cycle per chunk: < 0.05 dB of amplitude, nearly equal for all candidates)."""
    n_use = (x.size - tau) // n_period * n_period
    if n_use < n_period:
        return coarse_hz
    code = sample_code(prn, n_period, fs_hz)
    seg_ms = min(5, n_use // n_period)
    seg_len = seg_ms * n_period
    n_seg = n_use // seg_len
    y = x[tau : tau + n_seg * seg_len]
    t = (tau + np.arange(y.size)) / fs_hz
    wiped = (y.reshape(-1, n_period) * code).ravel() * np.exp(-2j * np.pi * coarse_hz * t)
    n_sub = max(1, n_period // 8)
    starts = (np.arange(n_seg)[:, None] * seg_len + np.arange(0, seg_len, n_sub)[None, :]).ravel()
    chunks = np.add.reduceat(wiped, starts).reshape(n_seg, -1)  # (n_seg, chunks per segment)
    ends = np.append(starts[1:], y.size)
    t_mid = ((tau + (starts + ends - 1) / 2.0) / fs_hz).reshape(n_seg, -1)
    lo, hi = np.ceil((coarse_hz - half_hz) / step_hz), np.floor((coarse_hz + half_hz) / step_hz)
    cand = step_hz * np.arange(lo, hi + 1)
    power = np.empty(cand.size)
    for i, fd in enumerate(cand):
        z = (chunks * np.exp(-2j * np.pi * (fd - coarse_hz) * t_mid)).sum(axis=1)
        power[i] = np.sum(np.abs(z) ** 2)
    return float(cand[int(np.argmax(power))])


def search_prn(
    x: np.ndarray,
    fs_hz: float,
    prn: int,
    cfg: AcquisitionConfig,
    doppler_center_hz: float = 0.0,
    doppler_half_width_hz: float | None = None,
    ffts: tuple[np.ndarray, np.ndarray] | None = None,
) -> AcqResult:
    """Search one PRN in complex baseband samples ``x`` (shape (n,), n ≥ ``samples_needed``).

    ``ffts`` = (dopplers, signal FFTs) lets several PRNs share one set of segment FFTs."""
    n_coh = int(round(fs_hz * 1e-3 * cfg.coherent_ms))
    n_period = int(round(fs_hz * 1e-3))
    k = cfg.noncoherent_count
    if x.size < n_coh * k:
        raise InputFormatError(f"acquisition needs {n_coh * k} samples, got {x.size}")
    bin_hz = cfg.doppler_bin_hz or 2.0 / (3.0 * cfg.coherent_ms * 1e-3)
    if ffts is None:
        half = cfg.doppler_max_hz if doppler_half_width_hz is None else doppler_half_width_hz
        dopplers = doppler_bins_hz(doppler_center_hz, half, bin_hz)
        sig = _signal_ffts(x, dopplers, fs_hz, n_coh, k)
    else:
        dopplers, sig = ffts
    corr = sp_fft.ifft(sig * _code_fft(prn, n_coh, fs_hz)[None, None, :], axis=2)
    power = np.sum(corr.real**2 + corr.imag**2, axis=1)  # (n_dopp, n_coh)
    # fold to one code period: a T-ms replica correlates at τ, τ + 1 ms, ...
    if n_coh != n_period and n_coh % n_period == 0:
        power = power.reshape(dopplers.size, -1, n_period).max(axis=1)
    # cell-averaging CFAR: the grid mean estimates K·σ² of the noise cells (signal cells are few);
    # this stays right when front-end filtering colours the noise (σ² ≠ N·P then)
    # Real captures carry spurs that repeat every millisecond, which correlate the K sums: the
    # noise cells are then moment-matched to Gamma(K_eff, θ) (K_eff = K, θ = 1 for white noise).
    i_d, tau = np.unravel_index(int(np.argmax(power)), power.shape)
    excl = 2 * int(np.ceil(fs_hz / CA_CHIP_RATE_HZ)) + 1
    mean_n, var_n = _noise_moments(power, int(tau), excl)
    metric_grid = power / max(mean_n / k, 1e-30)
    metric = float(metric_grid[i_d, tau])
    var_norm = var_n / max(mean_n / k, 1e-30) ** 2
    k_eff = min(float(k), k * k / max(var_norm, 1e-12))
    thr = cfar_threshold(cfg.pfa, metric_grid.size, k_eff, scale=k / k_eff)
    ratio = _peak_ratio(metric_grid[i_d], int(tau), fs_hz / CA_CHIP_RATE_HZ)
    detected = metric > thr and ratio >= cfg.min_peak_ratio
    fine = float(dopplers[i_d])
    if detected:
        fine = _fine_doppler(
            x, prn, fs_hz, int(tau), fine, bin_hz / 2.0 + cfg.fine_step_hz, cfg.fine_step_hz, n_period
        )
    # S ≈ K·(1 + SNR_coh), SNR_coh = C/N0·T → coarse C/N0 (includes the Doppler/code straddle loss)
    snr_coh = max(metric / k - 1.0, 1e-9)
    cn0 = 10.0 * np.log10(snr_coh / (n_coh / fs_hz))
    return AcqResult(prn, bool(detected), fine, int(tau), metric, thr, ratio, float(cn0))


def acquire(
    x: np.ndarray,
    fs_hz: float,
    prns: list[int] | tuple[int, ...],
    cfg: AcquisitionConfig,
    doppler_center_hz: float = 0.0,
) -> list[AcqResult]:
    """Cold search of several PRNs sharing the segment FFTs; results in the order of ``prns``."""
    if fs_hz < CA_CHIP_RATE_HZ:
        raise InputFormatError(f"sample rate {fs_hz} Hz is below the C/A chip rate; C/A needs >= 1.023 MHz")
    n_coh = int(round(fs_hz * 1e-3 * cfg.coherent_ms))
    bin_hz = cfg.doppler_bin_hz or 2.0 / (3.0 * cfg.coherent_ms * 1e-3)
    dopplers = doppler_bins_hz(doppler_center_hz, cfg.doppler_max_hz, bin_hz)
    sig = _signal_ffts(x, dopplers, fs_hz, n_coh, cfg.noncoherent_count)
    return [search_prn(x, fs_hz, p, cfg, ffts=(dopplers, sig)) for p in prns]


def predicted_doppler_hz(eph, approx_ecef_m: np.ndarray, t_s: float) -> float:
    """Hot start: Doppler [Hz] of a satellite seen from ``approx_ecef_m`` (ECEF m) at GPS time
    ``t_s``: −(v_sat · u)/λ − f_L1·(satellite clock drift), u the unit line of sight."""
    pos, vel, _, drift = sat_pos_vel_clock(eph, t_s)
    u = (pos - approx_ecef_m) / np.linalg.norm(pos - approx_ecef_m)
    return float(-(vel @ u) / (C_MPS / F_L1_HZ) - drift * F_L1_HZ)


def predicted_elevation_rad(eph, approx_ecef_m: np.ndarray, t_s: float) -> float:
    """Hot start: elevation [rad] of a satellite seen from ``approx_ecef_m`` at GPS time ``t_s``."""
    pos, _, _, _ = sat_pos_vel_clock(eph, t_s)
    return float(azimuth_elevation(pos, approx_ecef_m)[1])


class SearchPlanner:
    """Which PRNs to search, when and how, for the receiver's free channels.

    First block: every PRN of ``cfg.prns`` with the first-search settings (hot start: the
    predicted-visible ones first, around their predicted Doppler). Then every
    ``reacq_interval_s`` the next PRNs of the queue with the deeper re-acquisition settings (8 per
    attempt; missed ones go to the end, lost ones to the front). Hot start in addition: the long
    search of predicted-visible PRNs not tracked (``AcquisitionConfig.weak_*``)."""

    def __init__(self, cfg: ReceiverConfig, fs_hz: float, ephs: dict, approx_ecef_m: np.ndarray | None):
        self.cfg = cfg
        self.fs = fs_hz
        self.ephs = ephs  # PRN → ephemeris, shared with the receiver (which adds decoded ones)
        self.approx = approx_ecef_m
        self.hot = cfg.start == "hot" and approx_ecef_m is not None
        acq = cfg.acquisition
        self.reacq_cfg = acq.model_copy(
            update={"coherent_ms": acq.reacq_coherent_ms, "noncoherent_count": acq.reacq_noncoherent_count}
        )
        self.weak_cfg = acq.model_copy(
            update={
                "coherent_ms": acq.weak_coherent_ms,
                "noncoherent_count": acq.weak_noncoherent_count,
                "fine_step_hz": acq.weak_fine_step_hz,
            }
        )
        self.queue: list[int] = list(cfg.prns)
        self.full_search_done = False
        self.last_acq_sample = -math.inf
        self.last_weak_sample = -math.inf  # last long search of missed visible PRNs
        self.weak_tried: dict[int, int] = {}  # PRN → absolute sample of its last long search
        self.weak_misses: dict[int, int] = {}  # PRN → long searches that missed it in a row

    def prepare_start(self, t_s: float, nav) -> None:
        """Warm/hot start: ephemerides from ``nav`` at GPS time ``t_s``; hot: predicted-visible
        PRNs first in the queue, highest first."""
        if self.cfg.start == "cold" or nav is None:
            return
        vis = []
        for prn in self.cfg.prns:
            try:
                eph = nav.select(prn, t_s)
            except Exception:  # noqa: BLE001 - no usable record for this PRN
                continue
            self.ephs[prn] = eph
            if self.approx is not None:
                el = predicted_elevation_rad(eph, self.approx, t_s)
                if el > 0:
                    vis.append((el, prn))
        if vis:
            order = [p for _, p in sorted(vis, reverse=True)]
            self.queue = order + [p for p in self.queue if p not in order]

    def requeue(self, prn: int) -> None:
        """A lost PRN: first in the queue, searched at the next block."""
        self.queue.insert(0, prn)
        self.last_acq_sample = -math.inf

    def search(
        self,
        x: np.ndarray,
        x_start: int,
        t_s: float,
        tracked: set[int],
        n_free: int,
        settled_doppler_hz: dict[int, float],
    ) -> list[AcqResult]:
        """Run the search due at this block (samples ``x`` from absolute index ``x_start``, GPS
        time ``t_s``); detections strongest first — the caller starts the first ``n_free``.
        ``settled_doppler_hz``: measured Doppler of the channels past pull-in (PRN → Hz)."""
        if self.hot and self.full_search_done:
            found = self._weak_search(x, x_start, t_s, tracked, settled_doppler_hz)
            if found is not None:
                return found
        acq_cfg = self.reacq_cfg if self.full_search_done else self.cfg.acquisition
        need = samples_needed(self.fs, acq_cfg)
        if x.size < need or x_start - self.last_acq_sample < acq_cfg.reacq_interval_s * self.fs:
            return []
        self.last_acq_sample = x_start
        cand = [p for p in self.queue if p not in tracked]
        if self.full_search_done:
            cand = cand[:_SEARCH_PER_ATTEMPT]
        self.full_search_done = True
        if self.hot:
            results = [self._hot_search(x[:need], p, acq_cfg, t_s) for p in cand]
        else:
            results = acquire(x[:need], self.fs, cand, acq_cfg)
        found = sorted((r for r in results if r.detected), key=lambda r: -r.metric)
        missed = [r.prn for r in results if not r.detected]
        used = {r.prn for r in found[:n_free]}
        self.queue = (
            [p for p in self.queue if p not in used and p not in missed]
            + missed
            + [r.prn for r in found[n_free:]]
        )
        _LOG.info("acquisition at %.3f s: found %s", t_s, [(r.prn, round(r.doppler_hz)) for r in found])
        return found

    def _weak_search(
        self, x: np.ndarray, x_start: int, t_s: float, tracked: set[int], settled_doppler_hz: dict[int, float]
    ) -> list[AcqResult] | None:
        """Hot start: long search of predicted-visible PRNs the earlier searches missed, every
        ``weak_interval_s``; None when it is not due (the regular search may run instead)."""
        acq = self.cfg.acquisition
        need = samples_needed(self.fs, self.weak_cfg)
        if x.size < need or x_start - self.last_weak_sample < acq.weak_interval_s * self.fs:
            return None
        cand = self._visible_missed(x_start, t_s, tracked)[: acq.weak_prns_per_attempt]
        if not cand:
            return None
        clk_hz = self._clock_doppler_hz(t_s, settled_doppler_hz)
        if clk_hz is None and tracked:
            return None  # a channel in pull-in will give the clock drift (a narrower search) soon
        self.last_weak_sample = x_start
        half_hz = acq.hot_doppler_window_hz if clk_hz is None else acq.weak_doppler_window_hz
        results = [self._hot_search(x[:need], p, self.weak_cfg, t_s, clk_hz or 0.0, half_hz) for p in cand]
        for r in results:
            self.weak_tried[r.prn] = x_start
            self.weak_misses[r.prn] = 0 if r.detected else self.weak_misses.get(r.prn, 0) + 1
        found = sorted((r for r in results if r.detected), key=lambda r: -r.metric)
        _LOG.info("long search at %.3f s of %s: found %s", t_s, cand, [r.prn for r in found])
        return found

    def _visible_missed(self, x_start: int, t_s: float, tracked: set[int]) -> list[int]:
        """PRNs predicted above the horizon at ``t_s``, not tracked and due for a long search
        (back-off after misses), the least recently searched first, then the highest."""
        acq = self.cfg.acquisition
        vis = []
        for prn in self.cfg.prns:
            eph = self.ephs.get(prn)
            if prn in tracked or eph is None:
                continue
            last, misses = self.weak_tried.get(prn, -1), self.weak_misses.get(prn, 0)
            wait_s = min(acq.weak_interval_s * 2.0 ** max(misses - 1, 0), acq.weak_interval_max_s)
            if misses and x_start - last < wait_s * self.fs:
                continue
            el = predicted_elevation_rad(eph, self.approx, t_s)
            if el > 0:
                vis.append((last, -el, prn))
        return [p for _, _, p in sorted(vis)]

    def _predicted_doppler_hz(self, prn: int, t_s: float) -> float | None:
        eph = self.ephs.get(prn)
        if eph is None or self.approx is None:
            return None
        return predicted_doppler_hz(eph, self.approx, t_s)

    def _clock_doppler_hz(self, t_s: float, settled_doppler_hz: dict[int, float]) -> float | None:
        """Receiver clock drift as a Doppler [Hz]: median of measured − predicted Doppler over
        the channels past pull-in (None when there is none)."""
        diffs = []
        for prn, fd_meas in settled_doppler_hz.items():
            fd = self._predicted_doppler_hz(prn, t_s)
            if fd is not None:
                diffs.append(fd_meas - fd)
        return float(np.median(diffs)) if diffs else None

    def _hot_search(
        self, x: np.ndarray, prn: int, cfg, t_s: float, offset_hz: float = 0.0, half_hz: float | None = None
    ) -> AcqResult:
        """One PRN around its predicted Doppler + ``offset_hz`` ± ``half_hz`` (default: the hot
        window); a full search when it has no ephemeris."""
        fd = self._predicted_doppler_hz(prn, t_s)
        if fd is None:
            return acquire(x, self.fs, [prn], cfg)[0]
        return search_prn(x, self.fs, prn, cfg, fd + offset_hz, half_hz or cfg.hot_doppler_window_hz)
