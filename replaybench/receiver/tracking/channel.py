"""One tracking channel: the state machine around the numba tracking kernel.

acquired → PULL_IN (1 ms, FLL-assisted PLL, wide DLL) → TRACK (1 ms, PLL only, bit sync by the
histogram of prompt sign changes modulo 20 ms) → TRACK_BIT (coherent integration up to 20 ms
aligned on bit edges, narrow loops, navigation bits to the ``NavDecoder``) → LOST when C/N0
stays below the lock threshold (the receiver then re-acquires the PRN).

The kernel state/parameter rows are views into the receiver's (C, N) arrays, so one kernel call
advances every channel. The channel consumes the kernel's per-code-period output rows."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from replaybench.core.constants import CA_CHIP_RATE_HZ, F_L1_HZ
from replaybench.kernels import track_kernels as tk
from replaybench.receiver.acquisition import AcqResult
from replaybench.receiver.config import TrackingConfig
from replaybench.receiver.navdecode import NavDecoder
from replaybench.receiver.tracking.lock_detectors import (
    aligned_lock_indicator,
    m2m4_cn0_dbhz,
    nwpr_cn0_dbhz,
    pll_lock_indicator,
    tracking_cn0_dbhz,
)
from replaybench.receiver.tracking.loop_filters import dll_gain_per_s, fll_w0_radps, pll_w0_radps

__all__ = ["ChannelMode", "Channel", "BitSync"]

_BITSYNC_MIN_TRANSITIONS = 12  # sign changes in the winning bin before bit sync is declared
# the winning bin must beat the runner-up by this many Poisson standard deviations of the runner-up
# (noise-induced sign changes fall evenly into all 20 bins; at 30 dB-Hz 8 % of 1-ms signs are wrong)
_BITSYNC_MARGIN_SIGMA = 4.0
_CN0_MIN_ROWS = 100  # code periods after pull-in before the pre-bit-sync C/N0 uses only those
_HIST_EPOCHS = 1000  # prompt history kept for C/N0 and lock detection [code periods]


class ChannelMode(enum.IntEnum):
    IDLE = 0
    PULL_IN = 1
    TRACK = 2
    TRACK_BIT = 3
    LOST = 4


@dataclass(slots=True)
class BitSync:
    """Histogram of prompt sign changes by code-period count modulo 20 (Kaplan & Hegarty §5.6.1).

    Decided when the winning bin holds ≥ 12 changes and either 4× the runner-up (strong signals)
    or 4 Poisson σ more than the runner-up: noise-induced changes fall evenly into every bin and
    grow as fast as the true ones below ~31 dB-Hz, so a fixed ratio would never be reached."""

    hist: np.ndarray = field(default_factory=lambda: np.zeros(20, dtype=np.int64))
    prev_sign: float = 0.0

    def update(self, p_i: np.ndarray, epochs: np.ndarray) -> int:
        """Add prompts; return the bit-start offset (epoch mod 20) once decided, else −1."""
        signs = np.sign(p_i)
        prev = np.concatenate([[self.prev_sign], signs[:-1]])
        change = (signs != prev) & (prev != 0)
        np.add.at(self.hist, epochs[change].astype(np.int64) % 20, 1)
        self.prev_sign = float(signs[-1]) if signs.size else self.prev_sign
        best = int(np.argmax(self.hist))
        top, second = int(self.hist[best]), int(np.delete(self.hist, best).max())
        if top < _BITSYNC_MIN_TRANSITIONS:
            return -1
        if top >= 4 * max(1, second) or top - second >= _BITSYNC_MARGIN_SIGMA * math.sqrt(second):
            return best
        return -1


@dataclass(slots=True)
class Channel:
    """Tracking state of one satellite (see module docstring)."""

    prn: int
    state: np.ndarray  # (N_STATE,) view into the receiver's state array
    param: np.ndarray  # (N_PARAM,) view
    cfg: TrackingConfig
    fs_hz: float
    mode: ChannelMode = ChannelMode.IDLE
    t_start_epoch: int = 0
    bitsync: BitSync = field(default_factory=BitSync)
    bit_offset: int = -1
    nav: NavDecoder | None = None
    cn0_dbhz: float = float("nan")
    pll_lock: float = float("nan")
    low_cn0_s: float = 0.0
    lock_epochs: int = 0  # code periods since the carrier loop last (re)started
    settled_sample: float = float("inf")  # first sample after pull-in (observables only from here)
    hist: np.ndarray = field(default_factory=lambda: np.zeros((0, tk.N_OUT)))
    bit_acc: float = 0.0
    bit_acc_n: int = 0
    bit_epoch: int = -1
    fll_assist: bool = True  # FLL assist in this pull-in (off for weak acquisitions)

    def start(self, acq: AcqResult, abs_sample_of_search: int, first_track_sample: int) -> None:
        """Initialise the NCOs from an acquisition done on samples starting at absolute index
        ``abs_sample_of_search``; tracking begins at or after ``first_track_sample``."""
        dopp = acq.doppler_hz
        code_hz = CA_CHIP_RATE_HZ * (1.0 + dopp / F_L1_HZ)
        period = 1023.0 / code_hz * self.fs_hz  # samples per code period
        t0 = abs_sample_of_search + acq.code_phase_samples
        k = max(0, math.ceil((first_track_sample - t0) / period))
        t_code = t0 + k * period  # fractional sample index of a code start
        pos = math.ceil(t_code)
        st = self.state
        st[:] = 0.0
        st[tk.S_POS] = pos
        st[tk.S_CODE_PHASE] = (pos - t_code) * code_hz / self.fs_hz
        st[tk.S_CODE_FREQ] = code_hz
        st[tk.S_CARR_FREQ] = dopp
        st[tk.S_X2] = dopp
        self.nav = NavDecoder(self.prn)
        self.bitsync = BitSync()
        self.bit_offset = -1
        self.mode = ChannelMode.PULL_IN
        self.low_cn0_s = 0.0
        self.lock_epochs = 0
        self.settled_sample = float("inf")
        self.hist = np.zeros((0, tk.N_OUT))
        self.bit_acc, self.bit_acc_n, self.bit_epoch = 0.0, 0, -1
        self.fll_assist = self.cfg.fll_bw_hz > 0 and acq.cn0_dbhz >= self.cfg.fll_min_cn0_dbhz
        self._set_params(pull_in=True)

    def _set_params(self, pull_in: bool) -> None:
        c = self.cfg
        p = self.param
        narrow = self.mode == ChannelMode.TRACK_BIT
        p[tk.P_FS] = self.fs_hz
        p[tk.P_CHIP_HZ] = CA_CHIP_RATE_HZ
        p[tk.P_CARRIER_HZ] = F_L1_HZ
        p[tk.P_HALF_SPACING] = c.early_late_chips / 2.0
        p[tk.P_W0P] = pll_w0_radps(c.pll_bw_narrow_hz if narrow else c.pll_bw_hz, c.pll_order)
        p[tk.P_ORDER] = c.pll_order
        p[tk.P_W0F] = fll_w0_radps(c.fll_bw_hz, c.pll_order)
        p[tk.P_DLL_K] = dll_gain_per_s(c.dll_bw_narrow_hz if narrow else c.dll_bw_hz)
        p[tk.P_N_COH] = c.coherent_ms_after_bitsync if narrow else 1
        p[tk.P_BIT_OFFSET] = self.bit_offset if narrow else -1
        p[tk.P_FLL_ON] = 1.0 if (pull_in and self.fll_assist) else 0.0

    @property
    def active(self) -> bool:
        return self.mode in (ChannelMode.PULL_IN, ChannelMode.TRACK, ChannelMode.TRACK_BIT)

    def consume(self, rows: np.ndarray) -> None:
        """Digest the kernel output rows (n, N_OUT) of one buffer."""
        if rows.shape[0] == 0 or not self.active:
            return
        self.lock_epochs += rows.shape[0]
        self.hist = np.concatenate([self.hist, rows])[-_HIST_EPOCHS:]
        p_i, epochs = rows[:, tk.O_PI], rows[:, tk.O_EPOCH]
        if self.mode == ChannelMode.PULL_IN and self.lock_epochs * 1e-3 >= self.cfg.pull_in_s:
            self.settled_sample = float(rows[-1, tk.O_START])
            self.mode = ChannelMode.TRACK
            self._set_params(pull_in=False)
        elif self.mode == ChannelMode.TRACK:
            off = self.bitsync.update(p_i, epochs)
            if off >= 0:
                self.bit_offset = off
                self.mode = ChannelMode.TRACK_BIT
                self._set_params(pull_in=False)
        elif self.mode == ChannelMode.TRACK_BIT:
            self._bits(p_i, epochs)
        self._lock_check(rows.shape[0] * 1e-3)

    def _bits(self, p_i: np.ndarray, epochs: np.ndarray) -> None:
        """Sum the 1-ms prompts of each 20-ms bit (bit edges from bit sync) into hard decisions."""
        ep = epochs.astype(np.int64)
        edges = np.flatnonzero((ep - self.bit_offset) % 20 == 0)
        bounds = np.concatenate([[0], edges, [ep.size]])
        for k in range(bounds.size - 1):
            a, b = int(bounds[k]), int(bounds[k + 1])
            if k > 0:  # a bit edge at a: close the running bit
                if self.bit_acc_n == 20 and self.nav is not None:
                    self.nav.push(self.bit_acc, self.bit_epoch)
                self.bit_acc, self.bit_acc_n, self.bit_epoch = 0.0, 0, int(ep[a])
            if b > a:
                self.bit_acc += float(p_i[a:b].sum())
                self.bit_acc_n += b - a

    def _lock_check(self, dt_s: float) -> None:
        """C/N0 and phase-lock indicators over the history; LOST when C/N0 stays below
        ``cn0_lock_min_dbhz`` (or, after bit sync, cos 2Δφ below ``pll_lock_min``) for
        ``lost_lock_s``."""
        h = self.hist
        if self.mode == ChannelMode.TRACK_BIT:
            # NWPR and NBD/NBP on 20-ms groups aligned on bit edges
            start = int((self.bit_offset - h[0, tk.O_EPOCH]) % 20)
            seg = h[start:]
            self.cn0_dbhz = tracking_cn0_dbhz(seg[:, tk.O_PI], seg[:, tk.O_PQ], self.cfg.nwpr_m)
            self.pll_lock = aligned_lock_indicator(seg[:, tk.O_PI], seg[:, tk.O_PQ], 20)
        else:
            self.cn0_dbhz = self._cn0_before_bitsync()
            self.pll_lock = pll_lock_indicator(h[:, tk.O_PI], h[:, tk.O_PQ], 20)
        if self.mode == ChannelMode.PULL_IN:
            return
        bad = not (self.cn0_dbhz >= self.cfg.cn0_lock_min_dbhz)
        if self.mode == ChannelMode.TRACK_BIT:
            bad = bad or not (self.pll_lock >= self.cfg.pll_lock_min)
        self.low_cn0_s = self.low_cn0_s + dt_s if bad else 0.0
        if self.low_cn0_s >= self.cfg.lost_lock_s:
            self.mode = ChannelMode.LOST

    def _cn0_before_bitsync(self) -> float:
        """C/N0 before the bit edges are known: the moments estimator on the 1-ms prompts after
        pull-in (insensitive to data bits and to the carrier phase, unlike a decision-directed
        NWPR, which reads low while the PLL settles and high below 30 dB-Hz); the
        decision-directed NWPR on 10-ms groups while too few prompts are in or when the moments
        estimate is undefined (below ~25 dB-Hz)."""
        h = self.hist
        settled = h[h[:, tk.O_START] >= self.settled_sample]
        if settled.shape[0] >= _CN0_MIN_ROWS:
            cn0 = m2m4_cn0_dbhz(settled[:, tk.O_PI], settled[:, tk.O_PQ])
            if np.isfinite(cn0):
                return cn0
        s = np.sign(h[:, tk.O_PI])
        return nwpr_cn0_dbhz(np.abs(h[:, tk.O_PI]), h[:, tk.O_PQ] * s, 10)

    def stop(self) -> None:
        self.mode = ChannelMode.IDLE
