"""The ultra-tightly coupled modes on IQ (``utc``, ``utc-ms``): vector tracking.

Phase 1 (scalar): the wrapped :class:`ScalarReceiver` tracks and its observables feed the TC
navigator of the :class:`UltraTightFilter`, exactly as in ``tc`` / ``tc-ms``.

Phase 2 (vector), ``engage_after_s`` after the navigator has initialised: at the next block edge
every channel in bit-synchronised tracking with a time mark is handed over
(``UltraTightFilter.engage``, replica pseudorange measured from the channel's code NCO at that
sample; the navigator's clock bias is aligned on the median pseudorange innovation first, since the
scalar receiver steers its clock while the vector loop runs on a free receiver clock). From then on
the IQ is fed to the scalar receiver in pieces cut on a grid of ``T`` = ``period_ms`` (20 ms), and
at every grid point, for every vector channel:

- residuals of the period: code error = −(normalised early−late envelope of the last coherent
  interval) [chip] (the kernel's discriminator is > 0 when the incoming code is *ahead* of the
  replica, i.e. the true pseudorange is shorter); carrier frequency error = cross/dot ATAN
  discriminator on the last two coherent (bit-long) prompts + the mean NCO Doppler over them − the
  commanded Doppler; C/N0 the lower of the channel's 1-s estimate and one over the last 200 ms;
- ``VectorTracker.update`` then ``predict_nco``; the channel then runs the commanded code rate
  (its own DLL gain is set to 0 and its nominal chip rate rescaled so that the kernel's carrier-aided
  code NCO reproduces the command) and the commanded Doppler as the PLL frequency integrator: the
  channel's PLL stays on top of the vector carrier frequency as a proportional (first-order) phase
  loop, so carrier phase observables stay available while the signal is strong.

Vector channels never declare loss of lock (their ``lost_lock_s`` is infinite): through a jamming
interval or a blockage the tracker excludes their residuals (phase-error variance above the 35
dB-Hz threshold: from C/N0, or measured on the channel's discriminator outputs) and keeps driving
their NCOs from the INS-propagated filter, so tracking resumes without re-acquisition. Limits:
satellites not in bit-synchronised tracking at hand-over stay scalar and do not feed the navigator
any more; no acquisition of new satellites after the hand-over; the channels' integration periods
are not aligned on the common grid (each channel closes its 20-ms interval at its own bit edge),
so a command applies from up to one code period late."""

from __future__ import annotations

import collections
import dataclasses
import logging
import math
from collections.abc import Iterable

import numpy as np

from replaybench.core.constants import C_MPS, CA_CHIP_RATE_HZ, CA_CODE_LENGTH, F_L1_HZ
from replaybench.core.errors import ConfigError
from replaybench.core.records import IqBlock, Observation
from replaybench.kernels import track_kernels as tk
from replaybench.receiver.fusion.coupled import LOOKAHEAD_S, SensorFeed, follow_steering, invalid_reason
from replaybench.receiver.fusion.gnss_updates import gnss_measurements
from replaybench.receiver.fusion.vector import (
    ChannelResidual,
    NcoCommand,
    UltraTightFilter,
    VectorTracker,
    differenced_phase_variance_rad2,
    measured_loop_phase_variance_rad2,
)
from replaybench.receiver.scalar import EpochOutput, ScalarReceiver
from replaybench.receiver.tracking.channel import Channel, ChannelMode
from replaybench.receiver.tracking.lock_detectors import tracking_cn0_dbhz

__all__ = ["VectorReceiver", "VectorChannel", "carrier_error_hz"]

_LOG = logging.getLogger(__name__)
_FAST_CN0_MS = 200  # prompts of the short C/N0 estimate [code periods]
_FAST_CN0_EVERY = 5  # grid points between refreshes of the short C/N0 estimate (100 ms)
_CODE_SIGN = -1.0  # kernel DLL output > 0: incoming code ahead of the replica (shorter range)
_PROMPT_S = CA_CODE_LENGTH / CA_CHIP_RATE_HZ  # one kernel row: one C/A code period [s]


def carrier_error_hz(prev_iq: tuple[float, float], cur_iq: tuple[float, float], gap_s: float) -> float:
    """Cross/dot ATAN frequency discriminator (Kaplan & Hegarty §5.3, insensitive to a data-bit flip
    between the two prompts): incoming minus NCO frequency [Hz] over ``gap_s``."""
    dot = prev_iq[0] * cur_iq[0] + prev_iq[1] * cur_iq[1]
    cross = prev_iq[0] * cur_iq[1] - prev_iq[1] * cur_iq[0]
    if dot == 0.0 or not gap_s > 0.0:
        return 0.0
    return math.atan(cross / dot) / (2.0 * math.pi * gap_s)


@dataclasses.dataclass(slots=True)
class VectorChannel:
    """Bookkeeping of one vector-tracked channel between grid points."""

    index: int  # index into the scalar receiver's channel arrays
    last_epoch: float  # code-period count of the last kernel row consumed
    acc_i: float = 0.0  # coherent prompt of the open interval
    acc_q: float = 0.0
    acc_f: float = 0.0  # Σ NCO Doppler of the open interval's rows
    acc_n: int = 0
    prev: tuple[float, float, float, int] | None = None  # last closed interval (I, Q, mean f, n)
    cmd: NcoCommand | None = None  # command of the period that is running
    fast_cn0: float = math.nan  # short C/N0 estimate [dB-Hz] and grid points until its refresh
    fast_age: int = 0
    # Costas discriminator outputs [rad] of the last closed intervals (phase-error variance, "loop-total")
    phase_errs: collections.deque = dataclasses.field(default_factory=collections.deque)
    # first differences of the 1-ms Costas phases atan(Q/I) [rad] ("loop") and the last phase
    phase_diffs: collections.deque = dataclasses.field(default_factory=collections.deque)
    last_phase: float = math.nan


class VectorReceiver:
    """``process_block(IqBlock) -> list[EpochOutput]`` (module docstring)."""

    def __init__(
        self,
        scalar: ScalarReceiver,
        filt: UltraTightFilter,
        sensors: Iterable[tuple[str, np.ndarray]] = (),
        engage_after_s: float = 0.0,
        period_ms: int = 20,
    ) -> None:
        if period_ms != scalar.cfg.tracking.coherent_ms_after_bitsync:
            raise ConfigError(
                f"vector tracking period {period_ms} ms must equal tracking.coherent_ms_after_bitsync "
                f"({scalar.cfg.tracking.coherent_ms_after_bitsync} ms)"
            )
        if not engage_after_s >= 0.0:
            raise ConfigError(f"engage_after_s must be >= 0, got {engage_after_s}")
        self.scalar, self.filt = scalar, filt
        self.engage_after_s = float(engage_after_s)
        self.period_s = period_ms * 1e-3
        self.n_period = int(round(self.period_s * scalar.fs))
        self._sensors = SensorFeed(sensors)
        self._t_init_s = math.nan
        self._ready = False
        self.vt: VectorTracker | None = None
        self.vch: dict[int, VectorChannel] = {}
        self._clock = None  # free-running receiver clock of the vector phase
        self._next_grid = 0
        self.t_engaged_s = math.nan
        self.n_fused = 0
        self.n_valid = 0
        self.n_vector_steps = 0
        vcfg = filt.config
        self._n_phase = max(2, int(round(vcfg.phase_variance_window_s / self.period_s)))
        self._n_diffs = max(2, int(round(vcfg.phase_variance_window_s / _PROMPT_S)))
        self._loop_bw_hz = scalar.cfg.tracking.pll_bw_narrow_hz  # the channel PLL after bit sync
        self._ref_bw_hz = vcfg.pll_bw_hz  # the exclusion threshold's reference loop
        self._phase_source = vcfg.phase_variance_source

    # ---------------------------------------------------------------- public
    def process_block(self, block: IqBlock) -> list[EpochOutput]:
        if self.vt is None:
            out = self._scalar_phase(block)
            if self._ready and self.vt is None:
                self._engage(self.scalar.processed_to)
        else:
            out = self._vector_phase(block)
        self.n_valid += sum(1 for ep in out if ep.fix.valid)
        return out

    def summary(self) -> dict:
        s = dict(self.scalar.summary())
        s["scalar_valid_fixes"] = s.get("valid_fixes")  # the wrapped scalar receiver's own WLS fixes
        s["valid_fixes"] = self.n_valid
        s["fusion_epochs"] = self.n_fused
        s["fusion_initialised"] = bool(self.filt.navigator.initialised)
        s["vector_engaged_t_gps_s"] = self.t_engaged_s
        s["vector_channels"] = sorted(self.vch)
        s["vector_steps"] = self.n_vector_steps
        return s

    # ---------------------------------------------------------------- sensors
    def _feed(self, t_until_s: float) -> None:
        self._sensors.feed(self.filt.navigator, t_until_s)

    # ---------------------------------------------------------------- phase 1
    def _scalar_phase(self, block: IqBlock) -> list[EpochOutput]:
        out = []
        for ep in self.scalar.process_block(block):
            self._feed(ep.t_gps_s + LOOKAHEAD_S)
            fix = self.filt.process_scalar_epoch(ep.t_gps_s, ep.observations, ep.fix)
            nav = self.filt.navigator
            follow_steering(nav, ep)
            if nav.initialised:
                self.n_fused += 1
                if math.isnan(self._t_init_s):
                    self._t_init_s = ep.t_gps_s
                if fix.valid and ep.t_gps_s - self._t_init_s >= self.engage_after_s:
                    self._ready = True
            reason = "" if fix.valid else invalid_reason(nav, ep)
            out.append(dataclasses.replace(ep, fix=fix, reason=reason))  # sample index, observations kept
        return out

    # ---------------------------------------------------------------- hand-over
    def _replica_observation(self, ch: Channel, sample: float) -> Observation | None:
        """The channel's replica pseudorange at ``sample`` on the vector clock (observables.py
        formula, extrapolated from the last code period with its code NCO)."""
        mark = self.scalar._mark(ch)  # noqa: SLF001 - the scalar receiver's time mark of the channel
        if mark is None or ch.hist.shape[0] == 0:
            return None
        row = ch.hist[-1]
        chips = (sample - row[tk.O_START]) * row[tk.O_CODE_FREQ] / self.scalar.fs
        t_tx = mark[1] + (row[tk.O_EPOCH] - mark[0]) * 1e-3 + chips / CA_CHIP_RATE_HZ
        t_rx = self._clock.time_at(sample)
        return Observation(
            self._clock.absolute(t_rx), ch.prn, C_MPS * (t_rx - t_tx), float(row[tk.O_CARR_FREQ]),
            0.0, float(ch.cn0_dbhz), ch.lock_epochs * 1e-3,
        )

    def _engage(self, sample: int) -> None:
        sc = self.scalar
        self._clock = dataclasses.replace(sc.clock)  # frozen copy: no steering from now on
        t = self._t_at(sample)
        obs, idx = [], {}
        for i, ch in enumerate(sc.channels):
            if ch.mode != ChannelMode.TRACK_BIT or ch.prn not in sc.ephs:
                continue
            o = self._replica_observation(ch, sample)
            if o is not None and np.isfinite(o.pseudorange_m):
                obs.append(o)
                idx[ch.prn] = i
        if len(obs) < 4:
            return  # try again at the next block
        nav = self.filt.navigator
        self._feed(t + LOOKAHEAD_S)
        nav.advance_to(t)
        block = gnss_measurements(obs, nav.ins, nav.clock, nav.source, nav.cfg.gnss, t)
        pr_rows = [k for k, kind in enumerate(block.kinds) if kind == "pr"]
        if pr_rows:  # align the filter's clock bias on the free receiver clock
            nav.clock.bias_gps_m += float(np.median(block.innovation[pr_rows]))
        self.vt = self.filt.engage(t, {o.prn: o.pseudorange_m for o in obs})
        for prn, i in idx.items():
            ch = sc.channels[i]
            ch.cfg = ch.cfg.model_copy(update={"lost_lock_s": math.inf})
            sc.params[i, tk.P_DLL_K] = 0.0
            self.vch[prn] = VectorChannel(
                i, float(ch.hist[-1, tk.O_EPOCH]), phase_errs=collections.deque(maxlen=self._n_phase),
                phase_diffs=collections.deque(maxlen=self._n_diffs),
            )
        self.t_engaged_s = t
        self._next_grid = sample
        _LOG.info("vector tracking engaged at %.3f s on PRNs %s", t, sorted(idx))
        self._step(sample, first=True)

    def _t_at(self, sample: float) -> float:
        return self._clock.absolute(self._clock.time_at(sample))

    # ---------------------------------------------------------------- phase 2
    def _vector_phase(self, block: IqBlock) -> list[EpochOutput]:
        out = []
        s0, n = block.sample_index, block.samples.size
        if s0 > self._next_grid:  # a gap in the recording: restart the grid after it
            self._next_grid = s0 + self.n_period
        a = 0
        while a < n:
            b = min(n, self._next_grid - s0) if self._next_grid > s0 + a else n
            b = max(b, a + 1)
            piece = IqBlock(
                block.samples[a:b],
                block.t_gps_ns + round(a / self.scalar.fs * 1e9),
                s0 + a,
                block.sample_rate_hz,
            )
            for ep in self.scalar.process_block(piece):
                out.append(self._vector_epoch(ep))
            if s0 + b == self._next_grid:
                self._step(self._next_grid, first=False)
            a = b
        return out

    def _vector_epoch(self, ep: EpochOutput) -> EpochOutput:
        self._feed(ep.t_gps_s + LOOKAHEAD_S)
        fix = self.vt.fix(ep.t_gps_s)
        self.n_fused += 1
        excluded = {prn for prn, vc in self.vch.items() if vc.cmd is not None and vc.cmd.excluded}
        status = [
            dataclasses.replace(c, mode=("VECTOR_COAST" if c.prn in excluded else "VECTOR"))
            if c.prn in self.vch
            else c
            for c in ep.channels
        ]
        why = self.filt.navigator.invalid_reason or "solution not valid"
        reason = "" if fix.valid else f"vector tracking: {why}"
        return dataclasses.replace(ep, fix=fix, reason=reason, channels=status)

    def _step(self, sample: int, first: bool) -> None:
        """One grid point: residuals of the period that ended, filter update, NCO commands."""
        t = self._t_at(sample)
        self._feed(t + LOOKAHEAD_S)
        for prn in [p for p, vc in self.vch.items() if not self._still_tracked(p, vc)]:
            _LOG.info("PRN %d left its channel (a gap in the recording?): vector tracking stopped", prn)
            self.vt.stop_channel(prn)
            del self.vch[prn]
        if not first:
            res = {}
            for prn, vc in self.vch.items():
                r = self._residual(self.scalar.channels[vc.index], vc)
                if r is not None:
                    res[prn] = r
            self.vt.update(t, res)
            self.n_vector_steps += 1
        cmds = self.vt.predict_nco(t, self.period_s)
        for prn, cmd in cmds.items():
            vc = self.vch.get(prn)
            if vc is not None:
                self._apply(vc, cmd)
        self._next_grid = sample + self.n_period

    def _still_tracked(self, prn: int, vc: VectorChannel) -> bool:
        ch = self.scalar.channels[vc.index]
        return ch.prn == prn and ch.active

    def _residual(self, ch: Channel, vc: VectorChannel) -> ChannelResidual | None:
        """Residuals of the coherent intervals the channel closed since the last grid point (the
        last closed one; its predecessor for the frequency discriminator), vectorised over rows."""
        h = ch.hist
        new = h[int(np.searchsorted(h[:, tk.O_EPOCH], vc.last_epoch, side="right")):]
        if new.shape[0] == 0:
            return None
        vc.last_epoch = float(new[-1, tk.O_EPOCH])
        if self._phase_source == "loop":
            self._push_phase_diffs(vc, new)
        cum = np.cumsum(new[:, (tk.O_PI, tk.O_PQ, tk.O_CARR_FREQ)], axis=0)
        closes = np.flatnonzero(~np.isnan(new[:, tk.O_DLL_ERR]))
        if closes.size == 0:
            vc.acc_i, vc.acc_q, vc.acc_f = np.array([vc.acc_i, vc.acc_q, vc.acc_f]) + cum[-1]
            vc.acc_n += new.shape[0]
            return None
        last = int(closes[-1])
        before = int(closes[-2]) if closes.size >= 2 else -1
        cur = self._interval(vc, cum, before, last)
        prev = vc.prev
        if before >= 0:
            prev = self._interval(vc, cum, int(closes[-3]) if closes.size >= 3 else -1, before)
        code_err = _CODE_SIGN * float(new[last, tk.O_DLL_ERR])
        vc.phase_errs.extend(2.0 * math.pi * new[closes, tk.O_PLL_ERR])
        vc.prev = cur
        vc.acc_i, vc.acc_q, vc.acc_f = cum[-1] - cum[last]
        vc.acc_n = new.shape[0] - last - 1
        if prev is None or vc.cmd is None:
            return None
        gap_s = 0.5 * (prev[3] + cur[3]) * 1e-3
        f_in = carrier_error_hz(prev[:2], cur[:2], gap_s) + 0.5 * (prev[2] + cur[2])
        t_int_s = cur[3] * 1e-3
        return ChannelResidual(
            code_err, f_in - vc.cmd.carrier_freq_hz, self._cn0(ch, vc), t_int_s, self._phase_var(vc, t_int_s)
        )

    @staticmethod
    def _push_phase_diffs(vc: VectorChannel, rows: np.ndarray) -> None:
        """Append the first differences of the rows' 1-ms Costas phases atan(Q/I) (insensitive to
        data bits; phases and differences folded into [−π/2, π/2))."""
        ph = np.arctan2(rows[:, tk.O_PQ], rows[:, tk.O_PI])
        ph = np.mod(ph + 0.5 * math.pi, math.pi) - 0.5 * math.pi
        prev = vc.last_phase
        d = np.diff(ph, prepend=prev) if math.isfinite(prev) else np.diff(ph)
        vc.phase_diffs.extend(np.mod(d + 0.5 * math.pi, math.pi) - 0.5 * math.pi)
        vc.last_phase = float(ph[-1])

    def _phase_var(self, vc: VectorChannel, t_int_s: float) -> float | None:
        """The phase-error variance measured on the channel's discriminator outputs over the last
        ``phase_variance_window_s``: "loop" = the thermal jitter of the threshold's reference loop
        (B_n = vector.pll_bw_hz, 1-ms updates) on this signal, from the noise of the 1-ms Costas
        phases (``vector.differenced_phase_variance_rad2``); "loop-total" = the total variance of the
        channel PLL (B_n = tracking.pll_bw_narrow_hz) from its 20-ms outputs
        (``vector.measured_loop_phase_variance_rad2``). None until the window is full (the tracker
        then uses C/N0)."""
        if self._phase_source == "loop" and len(vc.phase_diffs) >= self._n_diffs:
            return differenced_phase_variance_rad2(
                np.fromiter(vc.phase_diffs, float), self._ref_bw_hz, _PROMPT_S
            )
        if self._phase_source == "loop-total" and len(vc.phase_errs) >= self._n_phase:
            return measured_loop_phase_variance_rad2(
                np.fromiter(vc.phase_errs, float), self._loop_bw_hz, t_int_s
            )
        return None

    @staticmethod
    def _interval(
        vc: VectorChannel, cum: np.ndarray, after: int, upto: int
    ) -> tuple[float, float, float, int]:
        """(ΣI, ΣQ, mean NCO Doppler, rows) of rows ``after`` < k ≤ ``upto`` of this step; ``after``
        = −1 adds the interval left open at the previous grid point."""
        if after < 0:
            i, q, f = np.array([vc.acc_i, vc.acc_q, vc.acc_f]) + cum[upto]
            n = vc.acc_n + upto + 1
        else:
            i, q, f = cum[upto] - cum[after]
            n = upto - after
        return float(i), float(q), float(f) / n, n

    def _cn0(self, ch: Channel, vc: VectorChannel) -> float:
        """The lower of the channel's 1-s C/N0 and one over the last 200 ms (refreshed every
        ``_FAST_CN0_EVERY`` grid points)."""
        if vc.fast_age <= 0:
            tail = ch.hist[-_FAST_CN0_MS:]
            start = int((ch.bit_offset - tail[0, tk.O_EPOCH]) % 20)
            fast = tracking_cn0_dbhz(tail[start:, tk.O_PI], tail[start:, tk.O_PQ], ch.cfg.nwpr_m)
            vc.fast_cn0 = float(fast)
            vc.fast_age = _FAST_CN0_EVERY
        vc.fast_age -= 1
        fast = vc.fast_cn0
        return float(min(ch.cn0_dbhz, fast)) if np.isfinite(fast) else float(ch.cn0_dbhz)

    def _apply(self, vc: VectorChannel, cmd: NcoCommand) -> None:
        """Run the commanded code rate and Doppler on the channel's kernel state (module docstring)."""
        st = self.scalar.states[vc.index]
        par = self.scalar.params[vc.index]
        d = cmd.carrier_freq_hz
        st[tk.S_CARR_FREQ] += d - st[tk.S_X2]  # keep the PLL's proportional term of the last interval
        st[tk.S_X2] = d
        st[tk.S_X1] = 0.0
        st[tk.S_CODE_FREQ] = cmd.code_freq_hz
        par[tk.P_CHIP_HZ] = cmd.code_freq_hz / (1.0 + d / F_L1_HZ)
        par[tk.P_DLL_K] = 0.0
        vc.cmd = cmd

