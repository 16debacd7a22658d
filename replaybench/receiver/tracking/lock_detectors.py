"""Lock detectors on 1-ms prompt correlations: C/N0 by the narrow-band/wide-band power ratio
(NWPR, Van Dierendonck in Parkinson & Spilker vol. I ch. 8; Kaplan & Hegarty §5.5) and the
PLL lock indicator cos 2Δφ = (I² − Q²)/(I² + Q²) of narrow-band sums."""

from __future__ import annotations

import numpy as np

__all__ = [
    "nwpr_cn0_dbhz",
    "m2m4_cn0_dbhz",
    "tracking_cn0_dbhz",
    "pll_lock_indicator",
    "aligned_lock_indicator",
    "M2M4_MIN_DBHZ",
]

# above this the moments estimator takes over from NWPR (REFERENCE.md: M2M4 over ~1 s is unbiased
# from 30 dB-Hz up, while NWPR over 20-ms groups loses several dB at 50 dB-Hz to the few degrees
# of carrier-phase motion a tracking PLL leaves inside each group)
M2M4_MIN_DBHZ = 38.0


def nwpr_cn0_dbhz(p_i: np.ndarray, p_q: np.ndarray, m: int, t_s: float = 1e-3) -> float:
    """C/N0 [dB-Hz] from consecutive prompts (n,) grouped by ``m`` (groups should not straddle
    a data bit: align them on bit edges once bits are synchronised).

    NBP = (ΣI)² + (ΣQ)², WBP = Σ(I² + Q²) per group, μ = mean(NBP/WBP),
    C/N0 = (μ − 1)/(T·(M − μ)). NaN when fewer than one group or μ ≤ 1.

    The mean of the per-group ratios reads 0.1–0.2 dB low below 30 dB-Hz over 1 s (Jensen); the
    ratio of the means, E[NBP]/E[WBP], would not, but it is dominated by the few high-power groups
    under pulsed or CW interference and collapsed the C/N0 of every satellite below the lock
    threshold in the CW regression case (J/N 30 dB), so the robust form stays."""
    n_groups = len(p_i) // m
    if n_groups < 1:
        return float("nan")
    i = np.asarray(p_i[: n_groups * m], dtype=float).reshape(n_groups, m)
    q = np.asarray(p_q[: n_groups * m], dtype=float).reshape(n_groups, m)
    nbp = i.sum(axis=1) ** 2 + q.sum(axis=1) ** 2
    wbp = (i * i + q * q).sum(axis=1)
    mu = float(np.mean(nbp / np.maximum(wbp, 1e-30)))
    if mu <= 1.0 or mu >= m:
        return float("nan") if mu <= 1.0 else float("inf")
    return float(10.0 * np.log10((mu - 1.0) / (t_s * (m - mu))))


def m2m4_cn0_dbhz(p_i: np.ndarray, p_q: np.ndarray, t_s: float = 1e-3) -> float:
    """C/N0 [dB-Hz] by the second/fourth moments of |P| (Pauluzzi & Beaulieu 2000): with
    M2 = E|P|², M4 = E|P|⁴, signal power Ps = sqrt(2·M2² − M4), noise Pn = M2 − Ps,
    C/N0 = Ps/(Pn·T). Insensitive to the carrier phase and to data bits. NaN when undefined."""
    p2 = np.asarray(p_i, dtype=float) ** 2 + np.asarray(p_q, dtype=float) ** 2
    if p2.size < 8:
        return float("nan")
    m2, m4 = float(p2.mean()), float((p2 * p2).mean())
    d = 2.0 * m2 * m2 - m4
    if d <= 0.0:
        return float("nan")
    ps = np.sqrt(d)
    pn = m2 - ps
    if pn <= 0.0:
        return float("inf")
    return float(10.0 * np.log10(ps / (pn * t_s)))


def tracking_cn0_dbhz(p_i: np.ndarray, p_q: np.ndarray, m: int, t_s: float = 1e-3) -> float:
    """The channel's C/N0: NWPR (robust at low C/N0), replaced by M2M4 over the same prompts
    when that reads above :data:`M2M4_MIN_DBHZ`."""
    moments = m2m4_cn0_dbhz(p_i, p_q, t_s)
    if np.isfinite(moments) and moments >= M2M4_MIN_DBHZ:
        return moments
    return nwpr_cn0_dbhz(p_i, p_q, m, t_s)


def pll_lock_indicator(p_i: np.ndarray, p_q: np.ndarray, m: int) -> float:
    """Mean of cos 2Δφ over groups of ``m`` prompts (1 = locked, 0 = random phase)."""
    n_groups = len(p_i) // m
    if n_groups < 1:
        return float("nan")
    i = np.asarray(p_i[: n_groups * m], dtype=float).reshape(n_groups, m)
    q = np.asarray(p_q[: n_groups * m], dtype=float).reshape(n_groups, m)
    # sum |I| keeps bit flips from cancelling within a group, sign of I restored per epoch
    si = np.abs(i).sum(axis=1)
    sq = (q * np.sign(i)).sum(axis=1)
    return float(np.mean((si * si - sq * sq) / np.maximum(si * si + sq * sq, 1e-30)))


def aligned_lock_indicator(p_i: np.ndarray, p_q: np.ndarray, m: int) -> float:
    """cos 2Δφ ≈ NBD/NBP over groups of ``m`` prompts aligned on data-bit edges (Kaplan & Hegarty
    §5.5, Van Dierendonck): NBD = (ΣI)² − (ΣQ)², NBP = (ΣI)² + (ΣQ)² per group, ratio of the
    group means. 0 on noise alone (unlike :func:`pll_lock_indicator`, whose Σ|I| reads ~0.85 on
    noise), ≈ cos(2Δφ)·(2·C·T/N0)/(2·C·T/N0 + 2) with a phase error Δφ (T = m ms; 0.86 at 25 dB-Hz,
    0.71 at 21 dB-Hz for m = 20 and Δφ = 0). NaN with fewer than one group."""
    n_groups = len(p_i) // m
    if n_groups < 1:
        return float("nan")
    i = np.asarray(p_i[: n_groups * m], dtype=float).reshape(n_groups, m).sum(axis=1)
    q = np.asarray(p_q[: n_groups * m], dtype=float).reshape(n_groups, m).sum(axis=1)
    nbp = float(np.sum(i * i + q * q))
    return float(np.sum(i * i - q * q)) / nbp if nbp > 0.0 else float("nan")
