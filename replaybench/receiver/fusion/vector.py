"""Vector tracking (``utc``, ``utc-ms``): the filter side of the ultra-tightly coupled receiver.

The TC navigator (INS + EKF) predicts, for every tracked channel, the pseudorange ρ̂ and
pseudorange rate ρ̇̂ (``gnss_updates``, which include the clock bias and drift). Each integration
period T the tracking loop asks for NCO commands and returns its discriminator outputs:

    code NCO     f_code = f_chip (1 − ρ̇_cmd / c),   ρ̇_cmd = (ρ̂(t + T) − ρ_rep(t)) / T
    carrier NCO  f_D    = −ρ̇̂(t) / λ                (Doppler relative to the L1 carrier)

so the code replica lands on the predicted pseudorange at the end of the period; ρ_rep is the
replica's pseudorange, integrated here from the commands. The hybrid observation of the thesis
is formed from the discriminators:

    pseudorange residual       δρ = λ_chip · ε_code        (ε_code: incoming − replica delay [chip])
    pseudorange-rate residual  δρ̇ = −λ · Δf                (Δf: incoming − NCO Doppler [Hz])

averaged over the periods of one filter interval (1/``update_rate_hz``, a pre-filter) and used as
EKF innovations with the TC rows of H. Noise of one period, for coherent integration T and
c = 10^(C/N0/10): early−late power DLL (spacing D) σ²_ε = D/(4Tc)·(1 + 2/((2 − D)Tc)) chip²
(the single-update form of the loop formula in REFERENCE.md, σ²_loop = 2 B_n T σ²_single), and a
cross-product FLL σ²_Δf = (1/(2πT))²·(1/(Tc))·(1 + 1/(2Tc)) Hz² (the difference of two phase
estimates of variance (1/(2Tc))(1 + 1/(2Tc)) rad² over T).

Exclusion: a channel's measurement is not used while its PLL phase-error variance exceeds the
value of the thermal-jitter formula σ²_φ = (B_n/c)(1 + 1/(2Tc)) rad² (REFERENCE.md) at
``exclusion_cn0_dbhz`` (35 dB-Hz) for the scalar loop's B_n and T (15 Hz, 1 ms: 5.49e-3 rad²).
By default (``phase_variance_source`` = "cn0") the variance is the formula at the channel's
measured C/N0 with B_n = ``pll_bw_hz`` and the period's T; with "loop" the tracking loop passes the
thermal phase-error variance of the threshold's loop (B_n = ``pll_bw_hz``, T = 1 ms) measured on the
noise of its own 1-ms Costas outputs (``differenced_phase_variance_rad2``: first differences, blind
to the receiver oscillator's phase noise, which is common to all channels and not a property of the
channel's signal; like for like with the threshold, so it is crossed at 35 dB-Hz); with
"loop-total" the total variance of its 20-ms discriminator outputs
(``measured_loop_phase_variance_rad2``, which includes that oscillator noise: on IQ with a TCXO it
exceeds the threshold on clean signals, docs/fusion.md).
Excluded channels keep receiving NCO commands from the INS-propagated filter, so they stay aligned
through outages and resume without re-acquisition."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from replaybench.core.constants import C_MPS, CA_CHIP_RATE_HZ
from replaybench.core.errors import ConfigError
from replaybench.core.records import Fix
from replaybench.receiver.fusion.error_model import N_STATES
from replaybench.receiver.fusion.gnss_updates import (
    LAMBDA_L1_M,
    ClockState,
    MeasurementBlock,
    SatPrediction,
    antenna_state,
    measurement_rows,
    predict_satellites,
)
from replaybench.receiver.fusion.tc import TcNavigator, build_tc, build_tc_ms

__all__ = [
    "VectorConfig",
    "ChannelResidual",
    "NcoCommand",
    "VectorTracker",
    "pll_phase_variance_rad2",
    "measured_loop_phase_variance_rad2",
    "differenced_phase_variance_rad2",
    "dll_single_variance_chip2",
    "fll_single_variance_hz2",
    "CHIP_M",
    "UltraTightFilter",
    "build_utc",
    "build_utc_ms",
]

CHIP_M = C_MPS / CA_CHIP_RATE_HZ  # C/A chip length [m]


def pll_phase_variance_rad2(cn0_dbhz, pll_bw_hz: float, integration_s: float) -> np.ndarray:
    """PLL thermal phase-error variance σ²_φ = (B_n/c)(1 + 1/(2Tc)) [rad²] (REFERENCE.md)."""
    c = 10.0 ** (np.asarray(cn0_dbhz, dtype=float) / 10.0)
    return pll_bw_hz / c * (1.0 + 1.0 / (2.0 * integration_s * c))


def measured_loop_phase_variance_rad2(
    phase_errors_rad: np.ndarray, loop_bw_hz: float, integration_s: float
) -> float:
    """The phase-error variance of a PLL measured from its own discriminator outputs [rad²]:
    s²·g/(1 + g) + m², g = 2·B_n·T, with s² and m the sample variance and mean of the last outputs
    (Costas atan(Q/I), one per integration T). Each output is d = e + n: the loop's phase error e
    over the interval plus the discriminator noise n of variance σ²_n = (1/(2Tc))(1 + 1/(2Tc)), and
    e is independent of that interval's n (the loop corrects afterwards). A loop of noise bandwidth
    B_n has var(e) = g·σ²_n (the relation that makes the thermal jitter (B_n/c)(1 + 1/(2Tc))), so
    var(d) = (1 + g)·σ²_n and var(e) = var(d)·g/(1 + g). The mean is the loop's static
    (dynamic-stress) phase error, counted in full."""
    e = np.asarray(phase_errors_rad, dtype=float)
    if e.size < 2:
        return float("nan")
    g = 2.0 * loop_bw_hz * integration_s
    return float(np.var(e, ddof=1) * g / (1.0 + g) + np.mean(e) ** 2)


def differenced_phase_variance_rad2(
    phase_diffs_rad: np.ndarray, loop_bw_hz: float, output_interval_s: float
) -> float:
    """Thermal phase-error variance of a PLL of noise bandwidth B_n measured from the first
    differences Δ_k = d_k − d_{k−1} of Costas discriminator outputs d_k taken every ``output_interval_s``
    T_d [rad²]: 2·B_n·T_d·σ²_n with σ²_n = var(Δ)/2 (the outputs' white noise; REFERENCE.md
    σ²_loop = 2 B_n T σ²_single). With T_d = 1 ms and σ²_n = (1/(2T_d c))(1 + 1/(2T_d c)) this is
    (B_n/c)(1 + 1/(2T_d c)), the thermal-jitter formula with the squaring loss of 1-ms outputs.
    A phase that wanders slowly against the outputs' rate (receiver oscillator phase noise, the
    loop's own corrections, dynamics) hardly enters the differences: a phase random walk of variance
    q per second adds q·T_d/3 to σ²_n (3.3e-4 rad² for the synthesized TCXO, q = 0.98 rad²/s, at
    1 ms; σ²_n is 0.18 rad² at 35 dB-Hz). The static phase error is not counted. Costas phases are
    known modulo π, so the differences are folded into [−π/2, π/2): σ²_n reads within 3 % of the
    formula from 35 dB-Hz up and saturates below (0.69× the formula at 32 dB-Hz, at most π²/12,
    the uniform distribution's variance, for no signal)."""
    x = np.asarray(phase_diffs_rad, dtype=float)
    if x.size < 2:
        return float("nan")
    return float(2.0 * loop_bw_hz * output_interval_s * 0.5 * np.var(x, ddof=1))


def dll_single_variance_chip2(cn0_dbhz, integration_s: float, spacing_chips: float) -> np.ndarray:
    """Variance of one early−late power discriminator output [chip²] (module docstring)."""
    c = 10.0 ** (np.asarray(cn0_dbhz, dtype=float) / 10.0)
    tc = integration_s * c
    return spacing_chips / (4.0 * tc) * (1.0 + 2.0 / ((2.0 - spacing_chips) * tc))


def fll_single_variance_hz2(cn0_dbhz, integration_s: float) -> np.ndarray:
    """Variance of one cross-product frequency discriminator output [Hz²] (module docstring)."""
    c = 10.0 ** (np.asarray(cn0_dbhz, dtype=float) / 10.0)
    tc = integration_s * c
    return (1.0 / (2.0 * np.pi * integration_s)) ** 2 / tc * (1.0 + 1.0 / (2.0 * tc))


class VectorConfig(BaseModel):
    """Vector-tracking settings."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    update_rate_hz: float = Field(50.0, gt=0.0, le=1000.0)  # EKF updates from the averaged residuals
    pll_bw_hz: float = Field(15.0, gt=0.0, le=100.0)  # B_n of the exclusion threshold
    threshold_integration_s: float = Field(1e-3, gt=0.0, le=0.1)  # T of the exclusion threshold
    exclusion_cn0_dbhz: float = Field(35.0, ge=0.0, le=60.0)
    # the tracking loop's phase-error variance: "cn0" = the thermal-jitter formula at the channel's
    # measured C/N0; "loop" = the same loop's jitter measured on the noise of the channel's 1-ms Costas
    # outputs (``differenced_phase_variance_rad2``, blind to the receiver oscillator's phase noise);
    # "loop-total" = the total variance of its 20-ms Costas outputs
    # (``measured_loop_phase_variance_rad2``; on IQ it is dominated by the synthesized TCXO's phase
    # noise and excludes every channel even on a clean signal, docs/fusion.md)
    phase_variance_source: Literal["cn0", "loop", "loop-total"] = "cn0"
    phase_variance_window_s: float = Field(0.5, gt=0.0, le=10.0)  # discriminator outputs used (on IQ)
    early_late_chips: float = Field(1.0, gt=0.0, lt=2.0)  # D, early-to-late spacing
    pr_floor_sigma_m: float = Field(0.5, ge=0.0)  # added to the discriminator noise (multipath etc.)
    prr_floor_sigma_mps: float = Field(0.02, ge=0.0)

    def phase_variance_threshold_rad2(self) -> float:
        return float(
            pll_phase_variance_rad2(self.exclusion_cn0_dbhz, self.pll_bw_hz, self.threshold_integration_s)
        )


@dataclass(slots=True)
class ChannelResidual:
    """Discriminator outputs of one channel over one integration period ending at the update time.
    ``code_error_chips`` > 0 when the incoming code is later than the replica (true pseudorange
    larger); ``carrier_freq_error_hz`` is incoming minus NCO Doppler."""

    code_error_chips: float
    carrier_freq_error_hz: float
    cn0_dbhz: float
    integration_s: float
    phase_error_var_rad2: float | None = None  # measured PLL variance; None → from C/N0


@dataclass(slots=True)
class NcoCommand:
    """What one channel's NCOs should run at over the next period."""

    code_freq_hz: float  # code chipping rate [chip/s]
    carrier_freq_hz: float  # carrier Doppler [Hz] (add the IF / nominal carrier in the loop)
    pseudorange_m: float  # filter-predicted pseudorange at the end of the period
    excluded: bool  # the channel's last residual failed the phase-variance test


@dataclass(slots=True)
class _Channel:
    replica_m: float  # pseudorange of the code replica at t_replica
    t_replica_s: float
    excluded: bool = False
    sums: np.ndarray = field(default_factory=lambda: np.zeros(2))  # Σ δρ, Σ δρ̇
    var_sums: np.ndarray = field(default_factory=lambda: np.zeros(2))  # Σ σ² of the single outputs
    n: int = 0


class VectorTracker:
    """Drive channel NCOs from the TC navigator and close the loop through it.

    Call order per integration period T, for all channels at once (times are receiver time):
    ``update(t, residuals)`` with the discriminators of the period that just ended at t, then
    ``predict_nco(t, T)`` for the next period. ``start_channel`` hands a channel over from scalar
    tracking (its measured pseudorange seeds the replica). ``fix(t)`` gives the output fix."""

    def __init__(self, navigator: TcNavigator, config: VectorConfig | None = None):
        if not navigator.initialised:
            raise ConfigError(
                "vector tracking needs an initialised navigator (run it on scalar epochs first)"
            )
        self.nav, self.cfg = navigator, config or VectorConfig()
        self.channels: dict[int, _Channel] = {}
        self._threshold = self.cfg.phase_variance_threshold_rad2()
        self._preds: dict[int, SatPrediction] = {}
        self._t_pred = -np.inf
        self._next_update_t = -np.inf
        self._last_block: MeasurementBlock | None = None

    @property
    def phase_variance_threshold_rad2(self) -> float:
        return self._threshold

    def start_channel(self, prn: int, pseudorange_m: float, t_gps_s: float) -> None:
        self.channels[prn] = _Channel(float(pseudorange_m), float(t_gps_s))
        self._t_pred = -np.inf

    def stop_channel(self, prn: int) -> None:
        self.channels.pop(prn, None)

    def replica_pseudorange_m(self, prn: int) -> float:
        return self.channels[prn].replica_m

    # ------------------------------------------------------------------ NCO side
    def _refresh(self, t: float) -> None:
        """Full prediction of every channel at ``t`` (INS advanced to t), at most at the update rate."""
        if t < self._t_pred + 1.0 / self.cfg.update_rate_hz - 1e-9 and set(self._preds) >= set(self.channels):
            return
        self.nav.advance_to(t)
        pos, vel = antenna_state(self.nav.ins, self.nav.cfg.gnss.lever_arm_b_m, t)
        replicas = {prn: ch.replica_m for prn, ch in self.channels.items()}  # light time from the replica
        self._preds = predict_satellites(
            self.nav.source, list(self.channels), t, pos, vel, self.nav.clock, self.nav.cfg.gnss, replicas
        )
        self._t_pred = t

    def _predicted(self, prn: int, t: float) -> tuple[float, float] | None:
        p = self._preds.get(prn)
        if p is None:
            return None
        return p.pseudorange_m + p.rate_mps * (t - self._t_pred), p.rate_mps

    def predict_nco(self, t_gps_s: float, integration_s: float) -> dict[int, NcoCommand]:
        """NCO commands for the period [t, t + T] of every channel (module docstring)."""
        if not integration_s > 0.0:
            raise ConfigError(f"integration_s must be > 0, got {integration_s}")
        self._refresh(t_gps_s)
        out = {}
        for prn, ch in self.channels.items():
            pred = self._predicted(prn, t_gps_s + integration_s)
            if pred is None:
                continue
            rho_end, rate = pred
            rate_cmd = (rho_end - ch.replica_m) / integration_s
            ch.replica_m, ch.t_replica_s = rho_end, t_gps_s + integration_s
            out[prn] = NcoCommand(
                CA_CHIP_RATE_HZ * (1.0 - rate_cmd / C_MPS), -rate / LAMBDA_L1_M, rho_end, ch.excluded
            )
        return out

    # ------------------------------------------------------------------ measurement side
    def update(self, t_gps_s: float, residuals: Mapping[int, ChannelResidual]) -> MeasurementBlock | None:
        """Accumulate the discriminator outputs of the period ending at ``t_gps_s``; once per filter
        interval, update the EKF with the averaged hybrid observations. Returns the block used."""
        for prn, r in residuals.items():
            ch = self.channels.get(prn)
            if ch is not None:
                self._accumulate(ch, r)
        if t_gps_s < self._next_update_t - 1e-9:
            return None
        self._next_update_t = t_gps_s + 1.0 / self.cfg.update_rate_hz
        return self._filter_update(t_gps_s)

    def _accumulate(self, ch: _Channel, r: ChannelResidual) -> None:
        var = r.phase_error_var_rad2
        if var is None or self.cfg.phase_variance_source == "cn0":
            var = float(pll_phase_variance_rad2(r.cn0_dbhz, self.cfg.pll_bw_hz, r.integration_s))
        ch.excluded = not (np.isfinite(var) and var <= self._threshold)
        if ch.excluded:
            ch.sums[:], ch.var_sums[:], ch.n = 0.0, 0.0, 0
            return
        ch.sums += (r.code_error_chips * CHIP_M, -LAMBDA_L1_M * r.carrier_freq_error_hz)
        ch.var_sums += (
            float(dll_single_variance_chip2(r.cn0_dbhz, r.integration_s, self.cfg.early_late_chips))
            * CHIP_M**2,
            float(fll_single_variance_hz2(r.cn0_dbhz, r.integration_s)) * LAMBDA_L1_M**2,
        )
        ch.n += 1

    def _filter_update(self, t: float) -> MeasurementBlock:
        self.nav.advance_to(t)
        nu, rows, var, prns, kinds = [], [], [], [], []
        for prn, ch in self.channels.items():
            p = self._preds.get(prn)
            if ch.n == 0 or p is None:
                continue
            mean = ch.sums / ch.n
            v = (
                ch.var_sums / ch.n**2
                + np.array([self.cfg.pr_floor_sigma_m, self.cfg.prr_floor_sigma_mps]) ** 2
            )
            h_pr, h_prr = measurement_rows(p, self.nav.ins, self.nav.cfg.gnss)
            nu += [mean[0], mean[1]]
            rows += [h_pr, h_prr]
            var += list(v)
            prns += [prn, prn]
            kinds += ["pr", "prr"]
            ch.sums[:], ch.var_sums[:], ch.n = 0.0, 0.0, 0
        block = MeasurementBlock(
            np.array(nu, float), np.array(rows).reshape(len(nu), N_STATES), np.array(var, float), prns, kinds
        )
        if block.size:
            before = self._clock_and_state()
            self.nav.apply_measurements(block)
            self._shift_predictions(before)
        self._last_block = block
        return block

    def _clock_and_state(self) -> tuple[np.ndarray, np.ndarray, ClockState]:
        c = self.nav.clock
        return (
            self.nav.ins.pos_ecef_m.copy(),
            self.nav.ins.vel_ecef_mps.copy(),
            ClockState(c.bias_gps_m, c.bias_gal_m, c.drift_mps),
        )

    def _shift_predictions(self, before: tuple[np.ndarray, np.ndarray, ClockState]) -> None:
        """Move the cached predictions by the correction just applied (first order), so NCO commands
        until the next full prediction use the corrected state."""
        pos0, vel0, clk0 = before
        dpos = self.nav.ins.pos_ecef_m - pos0
        dvel = self.nav.ins.vel_ecef_mps - vel0
        ddrift = self.nav.clock.drift_mps - clk0.drift_mps
        for prn, p in self._preds.items():
            db = self.nav.clock.bias_m(prn) - clk0.bias_m(prn)
            p.pseudorange_m += -float(p.los_e @ dpos) + db
            p.rate_mps += -float(p.los_e @ dvel) + ddrift

    def fix(self, t_gps_s: float) -> Fix:
        """Output fix at ``t_gps_s`` (the INS/EKF solution; satellites = channels in the last update)."""
        self.nav.advance_to(t_gps_s)
        return self.nav.fix_at(t_gps_s, self._last_block)


class UltraTightFilter:
    """The filter of ``utc`` / ``utc-ms``: TC on scalar observables until ``engage`` hands the
    channels over to vector tracking (``tracker``)."""

    def __init__(self, navigator: TcNavigator, config: VectorConfig):
        self.navigator, self.config = navigator, config
        self.tracker: VectorTracker | None = None

    def process_scalar_epoch(self, t_rx_gps_s: float, obs, gnss_fix: Fix | None = None) -> Fix:
        """Before engagement: a TC epoch on the scalar receiver's observations (``gnss_fix``: its own
        WLS fix, see ``TcNavigator.process_epoch``)."""
        return self.navigator.process_epoch(t_rx_gps_s, obs, gnss_fix)

    def engage(self, t_gps_s: float, pseudoranges_m: Mapping[int, float]) -> VectorTracker:
        """Start vector tracking of the given channels (PRN → current scalar pseudorange)."""
        self.tracker = VectorTracker(self.navigator, self.config)
        for prn, pr in pseudoranges_m.items():
            self.tracker.start_channel(prn, pr, t_gps_s)
        return self.tracker


def _split(config: Mapping | None) -> tuple[dict, VectorConfig]:
    cfg = dict(config or {})
    vec = cfg.pop("vector", None)
    try:
        vcfg = VectorConfig.model_validate(vec or {})
    except ValidationError as exc:
        parts = [
            f"vector.{'.'.join(str(x) for x in e['loc'])}: {e['msg']} (got {e.get('input')!r})"
            for e in exc.errors()
        ]
        raise ConfigError("invalid utc configuration: " + "; ".join(parts)) from None
    return cfg, vcfg


def build_utc(config: Mapping | None = None, nav=None) -> UltraTightFilter:
    """The ``utc`` filter: TcConfig fields plus an optional ``vector:`` mapping of VectorConfig."""
    tc_cfg, vcfg = _split(config)
    return UltraTightFilter(build_tc(tc_cfg, nav), vcfg)


def build_utc_ms(config: Mapping | None = None, nav=None) -> UltraTightFilter:
    """The ``utc-ms`` filter (vector tracking + odometer / NHC / visual updates)."""
    tc_cfg, vcfg = _split(config)
    return UltraTightFilter(build_tc_ms(tc_cfg, nav), vcfg)
