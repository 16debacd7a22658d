"""GPS L1 C/A IQ generator: every visible satellite from real broadcast ephemerides.

Block by block (100 ms), with bounded memory, deterministic and seekable: block b depends only
on (scenario, seed, b). For each block:

1. geometry at the 1 ms nodes (receiver clock) of the block, plus the two nodes of the
   filter margins (replaybench.synth.visibility: pseudorange with satellite clock, Klobuchar
   ionosphere with code delay and carrier advance, Saastamoinen troposphere, receiver clock);
2. rays from the environment (direct ray gains, echoes; replaybench.synth.environment) and the
   per-satellite C/N0 (elevation model and overrides, replaybench.synth.scenario.SignalsConfig);
3. per ray and 1 ms segment: code table offset (code phase at mid-segment), data signs of the
   code periods (LNAV bits from replaybench.gnss.lnav aligned to the satellite's transmit time),
   carrier phase and phase rate (exact at the segment start, linear within 1 ms);
4. kernels (replaybench.kernels.synth_kernels): ray sum, counter-based thermal noise,
   zero-phase front-end FIR, AGC gain and quantizer.

The truth (GNSS_TRUTH_DTYPE) is reported at the first sample of every block (10 Hz): C/N0 at the
antenna (``cn0_dbhz``) and after the front-end filter (``cn0_filtered_dbhz`` = cn0_dbhz −
``filter_loss_db``, replaybench.synth.iq_frontend.ca_filter_loss_db of the taps as built)."""

from __future__ import annotations

import logging
import math
import threading
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from replaybench.core.constants import C_MPS, CA_CHIP_RATE_HZ, CA_CODE_LENGTH, F_L1_HZ
from replaybench.core.errors import ConfigError
from replaybench.core.gpstime import NS_PER_S
from replaybench.core.sampleformat import encode_samples
from replaybench.core.sensors import GNSS_TRUTH_DTYPE
from replaybench.gnss.lnav import nav_bits
from replaybench.gnss.navdata import NavData
from replaybench.kernels.synth_kernels import fir_quantize, noise_fir_quantize, synth_rays
from replaybench.synth.clock import ReceiverClock
from replaybench.synth.environment import NodeView, OpenSkyConfig, RayPlan, plan_rays
from replaybench.synth.iq_frontend import (
    SUBSAMPLE_Q,
    ca_filter_loss_db,
    code_tables,
    filter_power_gain,
    frontend_taps,
    gauss_table,
    quantizer_for,
)
from replaybench.synth.scenario import Scenario
from replaybench.synth.trajectory import Trajectory
from replaybench.synth.visibility import NodeGeometry, SatelliteGeometry, plan_satellites

__all__ = ["IqGenerator", "SynthBlock", "BLOCK_MS", "IQ_SPAWN_KEY", "elevation_cn0_dbhz"]

log = logging.getLogger(__name__)

BLOCK_MS = 100  # block length [ms]
IQ_SPAWN_KEY = 0x1A51  # SeedSequence spawn key of the thermal-noise stream
_NOISE_INDEX_OFFSET = 1 << 20  # keeps the noise counter ≥ 0 in the filter margin of block 0
_BITS_MARGIN_S = 1.0  # nav bits start this long before the scenario start
_FIR_CHUNK = 512  # FIR accumulator length: inputs and accumulators stay in L1


def elevation_cn0_dbhz(cn0_zenith_dbhz: float, loss_db: float, el_rad) -> np.ndarray:
    """C/N0 at elevation el: zenith value − loss·(1 − sin el)² (SignalsConfig)."""
    el = np.asarray(el_rad, dtype=float)
    return cn0_zenith_dbhz - loss_db * (1.0 - np.sin(np.maximum(el, 0.0))) ** 2


@dataclass(slots=True)
class SynthBlock:
    """One generated block: the raw bytes (uint8 array, the sample format's layout) and the
    truth rows."""

    index: int
    first_sample: int
    raw: np.ndarray
    truth: np.ndarray  # GNSS_TRUTH_DTYPE rows, one per simulated satellite


@dataclass(slots=True)
class _Rays:
    sat: np.ndarray  # (R,) satellite index of each ray
    code_m: np.ndarray  # (R, M) code range
    carrier_m: np.ndarray  # (R, M) carrier range
    phase_cycles: np.ndarray  # (R,) extra phase (reflection)
    amp: np.ndarray  # (R, M) amplitude


class IqGenerator:
    """The generator of one scenario (module docstring). ``trajectory`` is the built trajectory
    (``scenario.trajectory.build(t0_gps_s, duration_s)``)."""

    def __init__(self, scenario: Scenario, nav: NavData, trajectory: Trajectory,
                 duration_s: float | None = None) -> None:
        fe, sig = scenario.frontend, scenario.signals
        self.scenario = scenario
        self.duration_s = float(duration_s if duration_s is not None else scenario.duration_s)
        self.fs = fe.sample_rate_hz
        self.n_per_ms = fe.samples_per_ms
        self.block_samples = BLOCK_MS * self.n_per_ms
        self.n_blocks = int(math.ceil(self.duration_s * 1000.0 / BLOCK_MS - 1e-9))
        self.t0_ns = scenario.start_gps_ns
        self.t0_s = self.t0_ns / NS_PER_S
        self.bits = fe.effective_bits
        if fe.bandwidth_hz is not None and fe.bandwidth_hz < self.fs and not fe.is_real and \
                abs(fe.if_freq_hz) + CA_CHIP_RATE_HZ > fe.bandwidth_hz / 2:
            raise ConfigError("frontend.bandwidth_hz: the filter is centred at 0 Hz and must contain "
                              "|if_freq_hz| ± 1.023 MHz")
        self.clock = ReceiverClock.build(scenario.clock, self.duration_s, scenario.seed)
        ephs = plan_satellites(nav, self.t0_s, self.duration_s, trajectory, sig.elevation_mask_deg,
                               sig.prns, sig.exclude_prns)
        if not ephs:
            log.warning("no satellite is in view during the scenario: the IQ will be noise only")
        iono = (nav.iono_alpha, nav.iono_beta) if sig.iono and nav.iono_alpha and nav.iono_beta else None
        if sig.iono and iono is None:
            raise ConfigError("signals.iono: the nav file has no ION ALPHA/BETA; set iono: false")
        self.trajectory = trajectory
        self.geometry = SatelliteGeometry(ephs, self.t0_s, self.duration_s, trajectory, self.clock, iono,
                                          sig.tropo)
        self.prns = self.geometry.prns
        n_tab = max(len(ephs), 1)
        self.tables = code_tables(self.prns if len(ephs) else [1], self.n_per_ms)[:n_tab]
        self._bits, self._t_ref_ns = self._nav_bits(ephs, nav)
        self.taps = frontend_taps(self.fs, fe.bandwidth_hz, fe.filter_taps,
                                  real_if_hz=fe.if_freq_hz if fe.is_real else None)
        # C/N0 loss of the front end for a correlator with an unfiltered replica (truth cn0_filtered_dbhz)
        self.filter_loss_db = (ca_filter_loss_db(self.taps, self.fs, fe.if_freq_hz) if self.taps.size > 1
                               else 0.0)
        self._amp_scale = math.sqrt(2.0) if fe.is_real else 1.0  # real IF: √2·Re(s) keeps power A²
        self.half = (self.taps.size - 1) // 2
        self.quantizer = quantizer_for(fe.sample_format, self.bits, fe.full_scale_sigma,
                                       math.sqrt(filter_power_gain(self.taps)))
        self._gauss = gauss_table()
        keys = np.random.SeedSequence(scenario.seed, spawn_key=(IQ_SPAWN_KEY,)).generate_state(2, np.uint32)
        self._keys = (int(keys[0]), int(keys[1]))
        self._local = threading.local()

    # -- set-up ------------------------------------------------------------------------------
    def _nav_bits(self, ephs, nav: NavData) -> tuple[np.ndarray, int]:
        t_start = self.t0_s - _BITS_MARGIN_S
        dur = self.duration_s + 2 * _BITS_MARGIN_S
        b0 = math.floor(t_start * 50 + 1e-9)
        out = np.zeros((max(len(ephs), 1), int(math.ceil(dur * 50)) + 2), dtype=np.uint8)
        if not self.scenario.signals.nav_data:
            return out, b0 * 20_000_000
        iono = (nav.iono_alpha, nav.iono_beta) if nav.iono_alpha and nav.iono_beta else None
        almanac = {e.prn: e for e in ephs}
        for k, eph in enumerate(ephs):
            bits, t_first = nav_bits(eph, t_start, dur, iono=iono, utc=nav.utc, almanac=almanac)
            if round(t_first * 50) != b0:
                raise ConfigError(f"nav bits of PRN {eph.prn} start at {t_first}, expected {b0 / 50}")
            n = min(bits.size, out.shape[1])
            out[k, :n] = bits[:n]
        return out, b0 * 20_000_000

    # -- per block -----------------------------------------------------------------------------
    def node_samples(self, b: int) -> np.ndarray:
        """Absolute sample indices of the nodes of block b: filter margin, 1 ms boundaries,
        filter margin, shape (BLOCK_MS + 3,)."""
        first = b * self.block_samples
        ms = first + np.arange(BLOCK_MS + 1, dtype=np.int64) * self.n_per_ms
        return np.concatenate(([first - self.half], ms, [ms[-1] + self.half]))

    def _rays(self, geo: NodeGeometry, b: int) -> tuple[_Rays, np.ndarray, np.ndarray]:
        sig = self.scenario.signals
        cn0 = elevation_cn0_dbhz(sig.cn0_dbhz, sig.elevation_loss_db, geo.el_rad)
        for k, prn in enumerate(self.prns):
            if int(prn) in sig.cn0_overrides_dbhz:
                cn0[k] = sig.cn0_overrides_dbhz[int(prn)]
        above = geo.el_rad >= np.radians(sig.elevation_mask_deg)
        amp_los = np.where(above, np.sqrt(2.0 * 10.0 ** (cn0 / 10.0) / self.fs), 0.0)
        env = self.scenario.environment
        if isinstance(env, OpenSkyConfig):  # no street geometry needed
            plan = RayPlan(np.ones(geo.el_rad.shape), np.ones(geo.el_rad.shape, dtype=bool))
        else:
            view = NodeView(geo.az_rad, geo.el_rad, self._heading(geo), self._along_track(geo))
            plan = plan_rays(env, view, self.scenario.seed, self.prns)
        code, carr = geo.code_range_m, geo.carrier_range_m
        sats = [np.arange(len(self.prns))]
        codes, carrs, phases, amps = [code], [carr], [np.zeros(len(self.prns))], [amp_los * plan.direct_gain]
        for e in plan.echoes:
            sats.append(np.array([e.sat]))
            codes.append(code[e.sat][None] + e.extra_path_m[None])
            carrs.append(carr[e.sat][None] + e.extra_path_m[None])
            phases.append(np.array([e.phase_cycles]))
            amps.append((amp_los[e.sat] * e.gain)[None])
        rays = _Rays(np.concatenate(sats), np.concatenate(codes), np.concatenate(carrs),
                     np.concatenate(phases), np.concatenate(amps))
        return rays, plan.los_visible & above, cn0

    def _heading(self, geo: NodeGeometry) -> np.ndarray:
        c_b_e = self.trajectory.attitude(self.t0_s + geo.tau_s[[0, -1]])
        fwd = c_b_e[:, :, 0]
        lat, lon = np.radians(geo.rx_lla[0]), np.radians(geo.rx_lla[1])
        east = np.array([-np.sin(lon), np.cos(lon), 0.0])
        north = np.array([-np.sin(lat) * np.cos(lon), -np.sin(lat) * np.sin(lon), np.cos(lat)])
        psi = np.arctan2(fwd @ east, fwd @ north)
        return np.interp(geo.tau_s, geo.tau_s[[0, -1]], np.unwrap(psi))

    def _along_track(self, geo: NodeGeometry) -> np.ndarray:
        arc = getattr(self.trajectory, "arc_length", None)
        if arc is None:
            return np.zeros(geo.tau_s.size)
        return np.asarray(arc(self.t0_s + geo.tau_s), dtype=float)

    def _segments(self, rays: _Rays, tau: np.ndarray, seg_len: np.ndarray):
        """Kernel parameters per ray and segment (module docstring, step 3)."""
        n = self.n_per_ms
        q = SUBSAMPLE_Q
        dt_ref = (self.t0_ns - self._t_ref_ns) / NS_PER_S
        chips = (dt_ref + tau[None, :] - rays.code_m / C_MPS) * CA_CHIP_RATE_HZ  # since the first bit
        lens = seg_len[None, :].astype(float)
        r0 = CA_CODE_LENGTH / n
        u = 0.5 * (chips[:, :-1] + chips[:, 1:]) / r0 - 0.5 * lens  # table samples at segment start
        uq = u * q
        iq = np.floor(uq).astype(np.int64)
        frac = (uq - iq).astype(np.float32)
        per = iq // (n * q)
        rem = iq - per * (n * q)
        j0 = rem // q
        dq = rem - j0 * q
        p_first = per.min(axis=1, keepdims=True)
        prel = per - p_first
        n_per = int(prel.max()) + 2 if prel.size else 2
        pidx = p_first + np.arange(n_per)[None, :]
        if self.scenario.signals.nav_data:
            bit = self._bits[rays.sat[:, None], np.clip(pidx // 20, 0, self._bits.shape[1] - 1)]
            psign = (1.0 - 2.0 * bit).astype(np.float32)
        else:
            psign = np.ones(pidx.shape, dtype=np.float32)
        phase = (self.scenario.frontend.if_freq_hz * tau[None, :] - F_L1_HZ * rays.carrier_m / C_MPS
                 + rays.phase_cycles[:, None])
        ph0 = phase[:, :-1] - np.floor(phase[:, :-1])
        w = np.diff(phase, axis=1) / np.maximum(lens, 1.0)
        amp = (rays.amp[:, :-1] * self._amp_scale).astype(np.float32)
        return j0, dq, frac, prel, psign, amp, ph0, w, chips, phase

    def block(self, b: int) -> SynthBlock:
        """Generate block b (0 ≤ b < n_blocks)."""
        if not 0 <= b < self.n_blocks:
            raise ConfigError(f"block index {b} outside 0..{self.n_blocks - 1}")
        nodes = self.node_samples(b)
        tau = nodes / self.fs
        out_i, out_q, acc_i, acc_q = self._workspace()
        truth = np.zeros(len(self.prns), dtype=GNSS_TRUTH_DTYPE)
        if not len(self.prns):
            out_i.fill(0.0)
            out_q.fill(0.0)
        else:  # synth_rays overwrites the whole buffer (nodes span it)
            geo = self.geometry.evaluate(tau)
            rays, visible, cn0 = self._rays(geo, b)
            seg_len = np.diff(nodes)
            j0, dq, frac, prel, psign, amp, ph0, w, chips, phase = self._segments(rays, tau, seg_len)
            seg_start = (nodes - nodes[0]).astype(np.int64)
            synth_rays(out_i, out_q, seg_start, self.tables, rays.sat.astype(np.int64), j0, dq, frac, prel,
                       psign, amp, ph0, w)
            truth = self._truth(geo, rays, chips, phase, w, visible)
        qz = self.quantizer
        out = np.empty(2 * self.block_samples, dtype=qz.dtype)
        if self.scenario.signals.noise:  # thermal noise, then front end and quantizer, in one pass
            first = int(nodes[0]) + _NOISE_INDEX_OFFSET
            noise_fir_quantize(out_i, out_q, first, self._keys[0], self._keys[1], 1.0, self._gauss, self.taps,
                               qz.gain, qz.mode, qz.lo, qz.hi, acc_i, acc_q, out)
        else:
            fir_quantize(out_i, out_q, self.taps, qz.gain, qz.mode, qz.lo, qz.hi, acc_i, acc_q, out)
        fmt = self.scenario.frontend.sample_format
        if fmt == "cpacked2":
            codes = out[0::2].astype(np.float32) + 1j * out[1::2].astype(np.float32)
            raw = np.frombuffer(encode_samples(codes, "cpacked2"), dtype=np.uint8)
        elif fmt == "packed2":
            raw = np.frombuffer(encode_samples(out[0::2].astype(np.float32), "packed2"), dtype=np.uint8)
        elif self.scenario.frontend.is_real:  # i8, i16: the in-phase (real) component only
            raw = np.ascontiguousarray(out[0::2]).view(np.uint8)
        else:
            raw = out.view(np.uint8)
        return SynthBlock(index=b, first_sample=b * self.block_samples, raw=raw, truth=truth)

    def _workspace(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per-thread float work buffers (sum buffers, FIR accumulators), reused from block to
        block: fresh multi-MB arrays would page-fault on every block."""
        ws = getattr(self._local, "ws", None)
        if ws is None:
            n_ext = self.block_samples + 2 * self.half
            ws = (np.empty(n_ext, np.float32), np.empty(n_ext, np.float32),
                  np.empty(_FIR_CHUNK, np.float32), np.empty(_FIR_CHUNK, np.float32))
            self._local.ws = ws
        return ws

    def _truth(self, geo: NodeGeometry, rays: _Rays, chips, phase, w, visible) -> np.ndarray:
        k = len(self.prns)
        rows = np.zeros(k, dtype=GNSS_TRUTH_DTYPE)
        rows["t_gps_s"] = self.t0_s + geo.tau_s[1]
        rows["prn"] = self.prns
        rows["range_m"] = geo.code_range_m[:, 1] - C_MPS * geo.rx_clock_s[1]
        rows["doppler_hz"] = w[:k, 1] * self.fs - self.scenario.frontend.if_freq_hz
        power = np.bincount(rays.sat, weights=rays.amp[:, 1].astype(float) ** 2, minlength=k)
        with np.errstate(divide="ignore"):
            rows["cn0_dbhz"] = np.where(power > 0, 10.0 * np.log10(power * self.fs / 2.0), np.nan)
        rows["cn0_filtered_dbhz"] = rows["cn0_dbhz"] - self.filter_loss_db
        rows["code_phase_chips"] = np.mod(chips[:k, 1], CA_CODE_LENGTH)
        rows["carrier_phase_cycles"] = phase[:k, 1] - self.scenario.frontend.if_freq_hz * geo.tau_s[1]
        rows["visible"] = visible[:, 1].astype(np.uint8)
        return rows

    def __iter__(self):
        return self.blocks()

    def blocks(self, workers: int = 1, first: int = 0):
        """Blocks first..n_blocks−1 in order. ``workers`` > 1 generates that many blocks at once
        in threads (the kernels release the GIL; blocks are independent), keeping at most
        2·workers blocks in memory; the output is identical whatever ``workers`` is."""
        if workers < 1:
            raise ConfigError(f"workers must be >= 1, got {workers}")
        if workers == 1:
            for b in range(first, self.n_blocks):
                yield self.block(b)
            return
        with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="synth") as pool:
            pending = deque()
            nxt = first
            while nxt < self.n_blocks or pending:
                while nxt < self.n_blocks and len(pending) < 2 * workers:
                    pending.append(pool.submit(self.block, nxt))
                    nxt += 1
                yield pending.popleft().result()
