"""The scalar receiver: streams IqBlocks through acquisition, tracking (numba kernel, all channels
per call), navigation decoding, observables and WLS PVT.

Memory is bounded: each block is processed with a short tail of the previous one (at most the
code period a channel has not finished), and channel histories are capped."""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable, Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from replaybench.core.constants import C_MPS, F_L1_HZ
from replaybench.core.errors import InputFormatError
from replaybench.core.records import Fix, IqBlock, Observation
from replaybench.dsp.codes import ca_code
from replaybench.gnss.orbit import geometric_range, sat_pos_vel_clock
from replaybench.kernels import track_kernels as tk
from replaybench.receiver.acquisition import SearchPlanner
from replaybench.receiver.config import ReceiverConfig
from replaybench.receiver.frontend import to_baseband
from replaybench.receiver.navdecode import TimeMark
from replaybench.receiver.observables import HatchFilter, ReceiverClock, observation_at
from replaybench.receiver.pvt import solve_pvt
from replaybench.receiver.tracking.channel import Channel, ChannelMode

__all__ = ["ChannelStatus", "EpochOutput", "ScalarReceiver"]

_LOG = logging.getLogger(__name__)
_IDLE_POS = 1.0e15  # S_POS of an idle channel: beyond any buffer, so the kernel skips it
_WEEK_S = 604_800.0
_SMOOTH_AFTER_S = 2.0  # lock time before a pseudorange enters the carrier-smoothing average [s]


@dataclass(slots=True)
class ChannelStatus:
    """Snapshot of one channel at an output epoch."""

    prn: int
    mode: str
    cn0_dbhz: float
    doppler_hz: float
    code_freq_hz: float
    pll_lock: float
    lock_time_s: float
    bit_sync: bool
    tow_known: bool
    ephemeris: bool


@dataclass(slots=True)
class EpochOutput:
    """Everything the receiver reports at one output epoch."""

    t_gps_s: float  # receiver time of the epoch (steered to GPS time after the first fix)
    fix: Fix
    reason: str  # why the fix is invalid ("" when valid)
    observations: list[Observation] = field(default_factory=list)
    channels: list[ChannelStatus] = field(default_factory=list)
    # absolute (fractional) sample index of the receive instant (NaN when not given): with the
    # recording's time stamps it places the observations against a truth
    sample_index: float = math.nan


class ScalarReceiver:
    """GPS L1 C/A scalar receiver (DESIGN.md mode ``scalar``)."""

    def __init__(
        self,
        cfg: ReceiverConfig,
        sample_rate_hz: float,
        if_freq_hz: float = 0.0,
        nav=None,
        approx_ecef_m=None,
    ) -> None:
        if not sample_rate_hz >= 1.023e6:
            raise InputFormatError(f"sample rate {sample_rate_hz} Hz is below the C/A chip rate (1.023 MHz)")
        self.cfg = cfg
        self.fs = float(sample_rate_hz)
        self.if_hz = float(if_freq_hz)
        self.nav = nav
        approx = approx_ecef_m if approx_ecef_m is not None else cfg.approx_ecef_m
        self.approx = None if approx is None else np.asarray(approx, dtype=float)
        n = cfg.n_channels
        self.states = np.zeros((n, tk.N_STATE))
        self.states[:, tk.S_POS] = _IDLE_POS
        self.params = np.zeros((n, tk.N_PARAM))
        self.params[:, tk.P_FS] = self.fs
        self.params[:, tk.P_CHIP_HZ] = 1.023e6
        self.params[:, tk.P_CARRIER_HZ] = F_L1_HZ
        self.params[:, tk.P_N_COH] = 1
        self.codes = np.zeros((n, tk.extended_code(ca_code(1)).size), dtype=np.int32)
        self.channels = [Channel(0, self.states[i], self.params[i], cfg.tracking, self.fs) for i in range(n)]
        self.hot_marks: dict[int, TimeMark] = {}
        self.hatch: dict[int, HatchFilter] = {}
        self.ephs: dict[int, object] = {}
        # cold start: only what the receiver decodes itself (subframe 4 page 18), never the /nav file
        self.iono = (None if nav is None or nav.iono_alpha is None or cfg.start == "cold"
                     else (nav.iono_alpha, nav.iono_beta))
        self.clock: ReceiverClock | None = None
        self.tail = np.zeros(0, np.complex64)
        self.tail_start = 0
        self.search = SearchPlanner(cfg, self.fs, self.ephs, self.approx)
        self.next_epoch_t = math.nan
        self.first_sample = None
        self.ttff_s = math.nan
        self.last_fix: Fix | None = None
        self.n_epochs = 0
        self.steer_m = 0.0  # total clock steering applied [m]
        self.processed_to = 0  # absolute sample index just past the last processed sample
        self.pool: ThreadPoolExecutor | None = None
        self.n_valid = 0
        self.reasons: dict[str, int] = {}

    # ---------------------------------------------------------------- public
    def run(self, blocks: Iterable[IqBlock]) -> Iterator[EpochOutput]:
        """Process blocks in order; yield output epochs as they complete."""
        for b in blocks:
            yield from self.process_block(b)

    def process_block(self, block: IqBlock) -> list[EpochOutput]:
        if abs(block.sample_rate_hz - self.fs) > 1e-6 * self.fs:
            raise InputFormatError(
                f"block sample rate {block.sample_rate_hz} Hz differs from the receiver's {self.fs} Hz"
            )
        if self.clock is None:
            t0 = block.t_gps_ns // 1_000_000_000
            self.clock = ReceiverClock(
                int(t0), (block.t_gps_ns - t0 * 1_000_000_000) / 1e9, float(block.sample_index), self.fs
            )
            self.first_sample = block.sample_index
            period = 1.0 / self.cfg.pvt.rate_hz
            self.next_epoch_t = (
                math.ceil(self.clock.time_at(block.sample_index) / period + 0.5) * period
            )  # offset
            self.search.prepare_start(block.t_gps_ns / 1e9, self.nav)
        x = to_baseband(block.samples, self.if_hz, self.fs, block.sample_index)
        x_start = block.sample_index
        if x_start != self.tail_start + self.tail.size:
            self.tail = np.zeros(0, np.complex64)  # a gap: channels that need the missing samples stall
            self.tail_start = x_start
        buf_start = self.tail_start
        self._maybe_acquire(x, x_start, buf_start)
        end = x_start + x.size
        self.processed_to = end
        self._track(self._pieces(x, x_start), buf_start)
        self._hot_time_marks()
        outs = self._epochs()
        keep = min([int(ch.state[tk.S_POS]) for ch in self.channels if ch.active] or [end])
        keep = max(keep, end - int(0.002 * self.fs))
        if keep >= x_start:
            self.tail = x[keep - x_start :].copy()
        else:  # a short block: part of the old tail is still needed
            self.tail = np.concatenate([self.tail[keep - buf_start :], x])
        self.tail_start = keep
        return outs

    def _pieces(self, x: np.ndarray, x_start: int) -> list[tuple[np.ndarray, int]]:
        """The tracking input of a block: the block itself, preceded by a short buffer holding the
        tail of the previous block and the first samples of this one — enough for every code
        period that starts in the tail to end in it — so the block is never copied whole.
        Same result as tracking over tail + block in one buffer: a period is correlated as soon
        as it fits, and each fits in one of the pieces."""
        if not self.tail.size:
            return [(x, x_start)]
        steps = [
            self.states[i, tk.S_CODE_FREQ] / self.fs
            for i, ch in enumerate(self.channels)
            if ch.active and self.states[i, tk.S_POS] < x_start
        ]
        steps = [s for s in steps if s > 0.0]
        if not steps:
            return [(x, x_start)]
        # the longest period (+ margin for a loop update inside the tail), at least 1 ms
        n_head = int(math.ceil(1.1 * 1023.0 / min(steps))) + 2
        if n_head >= x.size:
            return [(np.concatenate([self.tail, x]), self.tail_start)]
        return [(np.concatenate([self.tail, x[:n_head]]), self.tail_start), (x, x_start)]

    def summary(self) -> dict:
        """Run statistics for reports: epochs, valid fixes, TTFF and the reasons of invalid epochs."""
        return {
            "epochs": self.n_epochs,
            "valid_fixes": self.n_valid,
            "ttff_s": self.ttff_s,
            "no_fix_reasons": dict(self.reasons),
            "tracked_prns": sorted(ch.prn for ch in self.channels if ch.active),
        }

    # ---------------------------------------------------------------- acquisition
    def _maybe_acquire(self, x: np.ndarray, x_start: int, buf_start: int) -> None:
        free = [c for c in self.channels if not c.active]
        if not free:
            return
        t_s = self.clock.absolute(self.clock.time_at(x_start))
        tracked = {c.prn for c in self.channels if c.active}
        settled = {
            c.prn: float(c.hist[-1, tk.O_CARR_FREQ])
            for c in self.channels
            if c.mode in (ChannelMode.TRACK, ChannelMode.TRACK_BIT) and c.hist.shape[0]
        }
        found = self.search.search(x, x_start, t_s, tracked, len(free), settled)
        for r, ch in zip(found, free, strict=False):
            self._assign(ch, r, x_start)

    def _assign(self, ch: Channel, r, x_start: int) -> None:
        # by identity: the dataclass __eq__ of Channel would compare numpy arrays
        i = next(k for k, c in enumerate(self.channels) if c is ch)
        ch.prn = r.prn
        self.codes[i] = tk.extended_code(ca_code(r.prn))
        ch.start(r, x_start, x_start)
        self.hot_marks.pop(r.prn, None)
        self.hatch.pop(r.prn, None)

    # ---------------------------------------------------------------- tracking
    def _track(self, pieces: list[tuple[np.ndarray, int]], buf_start: int) -> None:
        """Run the tracking kernel over consecutive input pieces (array, absolute start index),
        then hand every channel its new code-period rows, in order."""
        rows_per_piece = []
        for buf, start in pieces:
            n_rows = int(buf.size / self.fs * 1000.0) + 3
            outs = np.zeros((len(self.channels), n_rows, tk.N_OUT))
            counts = np.zeros(len(self.channels), np.int64)
            self._track_kernel(buf.view(np.float32), start, outs, counts)
            rows_per_piece.append((outs, counts))
        for i, ch in enumerate(self.channels):
            if not ch.active:
                continue
            if self.states[i, tk.S_POS] < buf_start:
                ch.mode = ChannelMode.LOST  # its samples were dropped (a gap in the recording)
            if len(rows_per_piece) == 1:
                outs, counts = rows_per_piece[0]
                rows = outs[i, : counts[i]]
            else:
                rows = np.concatenate([o[i, : c[i]] for o, c in rows_per_piece])
            ch.consume(rows)
            if ch.nav is not None and ch.nav.ephemeris is not None:
                self.ephs[ch.prn] = ch.nav.ephemeris
            if ch.nav is not None and ch.nav.iono is not None and self.iono is None:
                self.iono = ch.nav.iono
            if ch.mode == ChannelMode.LOST:
                _LOG.info("PRN %d lost (C/N0 %.1f dB-Hz); back to acquisition", ch.prn, ch.cn0_dbhz)
                self.search.requeue(ch.prn)  # re-acquired at the next block
                ch.stop()
                self.states[i, tk.S_POS] = _IDLE_POS

    def _track_kernel(self, xr: np.ndarray, start: int, outs: np.ndarray, counts: np.ndarray) -> None:
        groups = self._groups()
        if len(groups) == 1:
            tk.track_channels(xr, start, self.codes, self.states, self.params, outs, counts)
            return
        # contiguous channel groups in parallel threads (the kernel runs without the GIL)
        futs = [
            self._pool().submit(
                tk.track_channels,
                xr,
                start,
                self.codes[a:b],
                self.states[a:b],
                self.params[a:b],
                outs[a:b],
                counts[a:b],
            )
            for a, b in groups
        ]
        for f in futs:
            f.result()

    def _groups(self) -> list[tuple[int, int]]:
        n = len(self.channels)
        k = min(self.cfg.threads, n)
        edges = [round(i * n / k) for i in range(k + 1)]
        return [(edges[i], edges[i + 1]) for i in range(k)]

    def _pool(self) -> ThreadPoolExecutor:
        if self.pool is None:
            self.pool = ThreadPoolExecutor(max_workers=self.cfg.threads, thread_name_prefix="rb-track")
        return self.pool

    def _hot_time_marks(self) -> None:
        """Hot start: the integer millisecond of a code epoch from ephemeris + position + time."""
        if self.cfg.start != "hot" or self.approx is None:
            return
        for ch in self.channels:
            if ch.mode not in (ChannelMode.TRACK, ChannelMode.TRACK_BIT) or ch.prn in self.hot_marks:
                continue
            eph = self.ephs.get(ch.prn)
            if eph is None or ch.hist.shape[0] == 0:
                continue
            row = ch.hist[-1]
            t_rx = self.clock.time_at(row[tk.O_START])  # offset from clock.t0_s
            t_abs = self.clock.absolute(t_rx)
            rng, _, _ = geometric_range(eph, self.approx, t_abs)
            _, _, clk, _ = sat_pos_vel_clock(eph, t_abs - float(rng) / C_MPS)
            sv_time = t_rx - float(rng) / C_MPS + float(clk)
            ms = round(sv_time * 1000.0) / 1000.0  # offset; t0_s is a whole second
            self.hot_marks[ch.prn] = TimeMark(int(row[tk.O_EPOCH]), ms, None)

    # ---------------------------------------------------------------- observables and PVT
    def _mark(self, ch: Channel) -> tuple[int, float] | None:
        """(epoch, SV transmit time as an offset from clock.t0_s) for a channel, or None."""
        tm = ch.nav.time_mark if ch.nav is not None else None
        if tm is not None:
            t_clock = self.clock.absolute(self.clock.time_at(ch.hist[-1, tk.O_START]))
            week = tm.week if tm.week is not None else round((t_clock - tm.tow_s) / _WEEK_S)
            return tm.epoch, (int(week) * int(_WEEK_S) - self.clock.t0_s) + tm.tow_s
        hm = self.hot_marks.get(ch.prn)
        if hm is not None:
            return hm.epoch, hm.tow_s
        return None

    def _epochs(self) -> list[EpochOutput]:
        ready = [
            ch
            for ch in self.channels
            if ch.active and ch.hist.shape[0] > 0 and ch.mode != ChannelMode.PULL_IN
        ]
        if not any(ch.active for ch in self.channels):
            s_max = self.tail_start  # nothing tracked: still report epochs (no fix, with a reason)
        elif ready:
            s_max = min(ch.hist[-1, tk.O_START] for ch in ready)
        else:
            return []
        out = []
        period = 1.0 / self.cfg.pvt.rate_hz
        while self.clock.sample_at(self.next_epoch_t) <= s_max:
            out.append(self._epoch(self.next_epoch_t, ready))
            self.next_epoch_t += period
        return out

    def _epoch(self, t_rx: float, ready: list[Channel]) -> EpochOutput:
        s = self.clock.sample_at(t_rx)
        obs = []
        for ch in ready:
            mark = self._mark(ch)
            if mark is None or s < ch.settled_sample:
                continue
            o = observation_at(
                ch.prn,
                ch.hist,
                s,
                self.fs,
                t_rx,
                mark[0],
                mark[1],
                ch.cn0_dbhz,
                ch.lock_epochs * 1e-3,
                self.clock.t0_s,
            )
            if o is not None:
                obs.append(o)
        if not any(c.active for c in self.channels):
            res_reason, fix = (
                "no satellite acquired (noise only, no visible satellite or wrong sample rate?)",
                None,
            )
        elif len(obs) < 4:
            res_reason, fix = (
                f"{len(obs)} satellites with transmit time (need 4; waiting for TOW/bit sync)",
                None,
            )
        else:
            x0 = self.last_fix.ecef_m if self.last_fix is not None else self.approx
            res = solve_pvt(
                self._smoothed(obs), self.ephs, self.clock.absolute(t_rx), self.cfg.pvt, self.iono, x0
            )
            fix, res_reason = res.fix, res.reason
            if not fix.valid and not res_reason:
                res_reason = "invalid solution"
        if fix is None:
            nan3 = np.full(3, np.nan)
            fix = Fix(self.clock.absolute(t_rx), nan3, nan3.copy(), math.nan, math.nan, len(obs), False)
        self.n_epochs += 1
        if fix.valid:
            self.n_valid += 1
            self.last_fix = fix
            if math.isnan(self.ttff_s):  # signal time processed when the first fix came out
                self.ttff_s = (self.processed_to - self.first_sample) / self.fs
            self.clock.steer(s, fix.clock_bias_m)
            self.steer_m += fix.clock_bias_m
            # observations keep the receiver time t_rx; the fix is labelled with GPS time
            fix.t_gps_s = self.clock.absolute(t_rx - fix.clock_bias_m / C_MPS)
        else:
            self.reasons[res_reason] = self.reasons.get(res_reason, 0) + 1
        return EpochOutput(fix.t_gps_s, fix, res_reason if not fix.valid else "", obs, self._status(), s)

    def _smoothed(self, obs: list[Observation]) -> list[Observation]:
        """Copies of the observations with carrier-smoothed pseudoranges (raw ones go to RINEX)."""
        win = self.cfg.pvt.carrier_smoothing_s * self.cfg.pvt.rate_hz
        out = []
        for o in obs:
            hf = self.hatch.setdefault(o.prn, HatchFilter(win, C_MPS / F_L1_HZ))
            if o.lock_time_s < _SMOOTH_AFTER_S:
                hf.reset()  # the DLL is still converging: do not let this epoch into the average
                out.append(o)
                continue
            # a clock steer shifts every pseudorange by the same amount: it is not a range change
            pr = o.pseudorange_m + self.steer_m
            sm = hf.update(pr, o.carrier_phase_cycles) - self.steer_m
            out.append(
                Observation(
                    o.t_gps_s, o.prn, sm, o.doppler_hz, o.carrier_phase_cycles, o.cn0_dbhz, o.lock_time_s
                )
            )
        return out

    def _status(self) -> list[ChannelStatus]:
        out = []
        for ch in self.channels:
            if not ch.active:
                continue
            last = ch.hist[-1] if ch.hist.shape[0] else np.full(tk.N_OUT, np.nan)
            out.append(
                ChannelStatus(
                    ch.prn,
                    ch.mode.name,
                    float(ch.cn0_dbhz),
                    float(last[tk.O_CARR_FREQ]),
                    float(last[tk.O_CODE_FREQ]),
                    float(ch.pll_lock),
                    ch.lock_epochs * 1e-3,
                    ch.bit_offset >= 0,
                    self._mark(ch) is not None,
                    ch.prn in self.ephs,
                )
            )
        return out
