"""The tightly coupled navigators ``tc`` and ``tc-ms``: an 18-state error-state EKF over the ECEF
INS (``fusion.ins``) with GNSS pseudorange/pseudorange-rate updates, plus odometer, non-holonomic,
zero-velocity and visual updates in the multi-sensor mode.

Timing: IMU rows (400 Hz) are mechanized by the numba kernel in chunks; the covariance is
propagated every 1/``filter_rate_hz`` (50 Hz) and before each update. Each update is closed
loop: the error estimate corrects position, velocity, attitude (C ← exp([ψ×]) C), the IMU bias
estimates and the clock, and the error state restarts at zero. Aiding rows are applied at their
own time stamps, GNSS at the epoch times; one ``Fix`` is output per GNSS epoch.

The stages around the filter loop live beside it: configuration (``fusion.tc_config``), the
snapshot fixes and start of the filter (``fusion.snapshot_fix``, ``fusion.tc_init``), receiver
clock steps (``fusion.tc_clock``), and fix validity and output (``fusion.tc_fix``)."""

from __future__ import annotations

import logging
from collections.abc import Iterable, Iterator, Mapping, Sequence

import numpy as np

from replaybench.core.errors import ConfigError
from replaybench.core.frames import ecef_to_geodetic, rot_ecef_to_enu
from replaybench.core.records import Fix, Observation
from replaybench.core.rotations import so3_exp
from replaybench.core.sensors import IMU_DTYPE
from replaybench.receiver.fusion import aiding
from replaybench.receiver.fusion.carrier_rate import CarrierRateRows
from replaybench.receiver.fusion.ekf import ErrorStateEkf, chi2_gate_threshold, discretize
from replaybench.receiver.fusion.error_model import (
    ATT,
    BA,
    BG,
    CLK_GAL,
    CLK_GPS,
    DRIFT,
    N_STATES,
    POS,
    VEL,
    error_dynamics,
    noise_input,
    noise_psd,
)
from replaybench.receiver.fusion.gnss_updates import (
    ClockState,
    MeasurementBlock,
    SatelliteSource,
    antenna_state,
    gnss_measurements,
    stack_blocks,
)
from replaybench.receiver.fusion.ins import ImuCorrection, InsState, imu_arrays, mechanize
from replaybench.receiver.fusion.snapshot_fix import spp_fix
from replaybench.receiver.fusion.tc_clock import absorb_clock_jump
from replaybench.receiver.fusion.tc_config import TcConfig, tc_config_from
from replaybench.receiver.fusion.tc_fix import fix_validity, horizontal_sigma_m, solution_fix
from replaybench.receiver.fusion.tc_init import FilterStart, InitWindow, filter_start

__all__ = ["TcNavigator", "build_tc", "build_tc_ms"]

_LOG = logging.getLogger(__name__)
_TOL_S = 1e-6  # time-stamp tolerance [s]
_GNSS_KINDS = frozenset({"pr", "prr", "cprr"})  # rows that make a solution a GNSS(-aided) one
# aiding rows that observe the speed along the track, i.e. bound the dead-reckoning drift; NHC, ZARU
# and visual heading change only constrain the lateral/vertical velocity and the attitude
_DR_AIDING_KINDS = frozenset({"odometer", "zupt", "visual_translation"})


class TcNavigator:
    """Streaming TC navigator. Feed sensor rows with ``add_sensor`` (ahead of the GNSS epochs),
    then call ``process_epoch`` once per GNSS epoch; or use ``run``."""

    def __init__(self, config: TcConfig, nav, multisensor: bool = False):
        self.cfg, self.multisensor = config, multisensor
        self.source = SatelliteSource(nav)
        self.noise = config.process_noise()
        self._q_psd = noise_psd(self.noise)
        self._gate = chi2_gate_threshold(config.gate_probability)
        self._imu = np.empty(0, IMU_DTYPE)
        self.aid = aiding.AidingQueue(config.aiding_params())
        self.ins: InsState | None = None
        self.kf: ErrorStateEkf | None = None
        self.clock = ClockState()
        self.bias_a, self.bias_g = np.zeros(3), np.zeros(3)
        self._window = InitWindow()  # valid snapshot fixes until the filter starts
        self._t_prop = 0.0
        self._acc_f, self._acc_dt = np.zeros(3), 0.0
        self._last_w = np.zeros(3)
        self._ned = np.eye(3)
        self._ned_at: np.ndarray | None = None
        self._x0: np.ndarray | None = None
        self._carrier = CarrierRateRows(config.carrier_rate_sigma_mps)
        self._disp = np.zeros(3)  # nominal displacement since the last GNSS epoch [m]
        self.t_last_gnss_s = -np.inf  # state time of the last accepted GNSS row
        self.t_last_aiding_s = -np.inf  # ... of the last accepted odometer / ZUPT / visual-translation row
        self.invalid_reason = ""  # why the last output fix is not valid ("" when it is)

    # ------------------------------------------------------------------ feeding
    def add_sensor(self, topic: str, rows: np.ndarray) -> None:
        """Buffer a batch of ``/imu``, ``/odometer`` or ``/visual`` rows (others are ignored)."""
        if topic == "/imu":
            self._imu = np.concatenate([self._imu, rows.astype(IMU_DTYPE, copy=False)])
        else:
            self.aid.add(topic, rows)

    @property
    def initialised(self) -> bool:
        return self.ins is not None

    def run(
        self,
        epochs: Iterable[tuple[float, Sequence[Observation]]],
        sensors: Iterable[tuple[str, np.ndarray]] = (),
        lookahead_s: float = 1.0,
    ) -> Iterator[Fix]:
        """Fixes for GNSS epochs ``(t_rx_gps_s, observations)``; sensor batches ``(topic, rows)`` in
        time order are read until the IMU covers each epoch plus ``lookahead_s``."""
        it = iter(sensors)
        done = False
        for t, obs in epochs:
            while not done and (self._imu.size == 0 or self._imu["t_gps_s"][-1] < t + lookahead_s):
                try:
                    self.add_sensor(*next(it))
                except StopIteration:
                    done = True
            yield self.process_epoch(t, obs)

    # ------------------------------------------------------------------ one epoch
    def process_epoch(
        self, t_rx_gps_s: float, obs: Sequence[Observation], gnss_fix: Fix | None = None
    ) -> Fix:
        """Fuse one GNSS epoch (receiver time ``t_rx_gps_s``) and return the fix at that time.
        ``gnss_fix``: the receiver's own GNSS-only fix of the epoch (e.g. the scalar receiver's
        carrier-smoothed WLS); while the filter is not initialised, a valid one is output and used
        for the initialisation instead of the navigator's snapshot SPP."""
        if self.ins is None:
            return self._pre_init(t_rx_gps_s, obs, gnss_fix)
        held = self._aiding_until(t_rx_gps_s, hold_at_t=True) if self.multisensor else []
        self._advance(t_rx_gps_s)
        self._refresh_ned()
        block = gnss_measurements(obs, self.ins, self.clock, self.source, self.cfg.gnss, t_rx_gps_s)
        absorb_clock_jump(block, self.clock, self.kf.P, self.cfg)
        blocks = [block, self._carrier_rows(t_rx_gps_s, obs, block), *held]
        used = self._apply(stack_blocks(blocks))
        self._disp = -self.ins.vel_ecef_mps * (t_rx_gps_s - self.ins.t_gps_s)
        return self._fix(t_rx_gps_s, block, used[: block.size])

    def _carrier_rows(
        self, t: float, obs: Sequence[Observation], block: MeasurementBlock
    ) -> MeasurementBlock:
        """Carrier-phase range-rate rows against the previous epoch (``fusion.carrier_rate``)."""
        if not self.cfg.use_carrier_rate:
            return stack_blocks([])
        used = {p for p, k in zip(block.prns, block.kinds, strict=True) if k == "pr"}
        pos, vel = antenna_state(self.ins, self.cfg.gnss.lever_arm_b_m, t)
        disp = self._disp + vel * (t - self.ins.t_gps_s)
        return self._carrier.rows(obs, used, t, pos, disp, self.clock, self.source, self.cfg.gnss)

    def advance_to(self, t_gps_s: float) -> None:
        """Mechanize the buffered IMU rows up to ``t_gps_s`` and apply the multi-sensor updates stamped
        up to then (used by the vector tracker between GNSS updates)."""
        if self.ins is None:
            raise ConfigError("the navigator is not initialised yet: feed GNSS epochs first")
        if self.multisensor:
            self._aiding_until(t_gps_s)
        self._advance(t_gps_s)

    def apply_measurements(self, block: MeasurementBlock) -> np.ndarray:
        """Gated closed-loop update with externally formed rows (e.g. vector-tracking residuals);
        returns the accepted mask."""
        return self._apply(block)

    def fix_at(
        self, t_gps_s: float, block: MeasurementBlock | None = None, used: np.ndarray | None = None
    ) -> Fix:
        """The navigation solution at ``t_gps_s`` (after ``advance_to``) as a Fix."""
        self._refresh_ned()
        if block is None:
            block = MeasurementBlock(np.zeros(0), np.zeros((0, N_STATES)), np.zeros(0), [], [])
        return self._fix(t_gps_s, block, np.ones(block.size, bool) if used is None else used)

    def position_covariance_m2(self) -> np.ndarray:
        """Current ECEF position error covariance (3, 3)."""
        return self.kf.P[POS, POS].copy()

    # ------------------------------------------------------------------ initialisation
    def _pre_init(self, t: float, obs: Sequence[Observation], gnss_fix: Fix | None = None) -> Fix:
        """Before the filter runs: the snapshot fix of the epoch (the receiver's own when valid with
        a velocity), recorded with the IMU rows up to ``t``; starts the filter when it can."""
        if gnss_fix is not None and gnss_fix.valid and np.all(np.isfinite(gnss_fix.vel_ecef_mps)):
            fix = gnss_fix
        else:
            fix = spp_fix(obs, t, self.source, self.cfg.wls, self._x0)
        k = int(np.searchsorted(self._imu["t_gps_s"], t + _TOL_S, side="right"))
        seen, self._imu = self._imu[:k], self._imu[k:]
        if not fix.valid:
            return fix
        self._x0 = fix.ecef_m
        if self._window.observe(t, fix, seen, self.cfg):
            self._start(t, filter_start(self.cfg, self._window, t, fix, seen, from_gnss_fix=fix is gnss_fix))
        return fix

    def _start(self, t: float, start: FilterStart) -> None:
        """Run the filter from ``start`` (``fusion.tc_init``) at epoch ``t``."""
        self.ins, self.bias_g, self.clock = start.ins, start.gyro_bias_radps, start.clock
        self.kf = ErrorStateEkf(start.P0, gate_nis=self._gate)
        self._t_prop = t
        self.t_last_gnss_s = t  # the filter starts from this epoch's GNSS fix
        self.aid.start(t)
        self._refresh_ned()
        yaw_deg = np.degrees(start.yaw_rad)
        _LOG.debug("tc initialised at %.3f s: yaw %.1f deg, %d rest IMU rows", t, yaw_deg, start.n_rest)

    # ------------------------------------------------------------------ propagation
    def _advance(self, t_target: float) -> None:
        """Mechanize every buffered IMU row up to ``t_target``, propagating P at the filter rate."""
        dt_f = 1.0 / self.cfg.filter_rate_hz
        t_imu = self._imu["t_gps_s"]
        k_end = int(np.searchsorted(t_imu, t_target + _TOL_S, side="right"))
        k = 0
        while k < k_end:
            j = int(np.searchsorted(t_imu, self._t_prop + dt_f + _TOL_S, side="right"))
            j = max(min(j, k_end), k + 1)
            self._mechanize(self._imu[k:j])
            k = j
            if self.ins.t_gps_s >= self._t_prop + dt_f - _TOL_S:
                self._propagate()
        self._imu = self._imu[k_end:]

    def _mechanize(self, rows: np.ndarray) -> None:
        t, f, w = imu_arrays(rows)
        corr = ImuCorrection(self.bias_a.copy(), self.bias_g.copy())
        dt = np.diff(np.concatenate([[self.ins.t_gps_s], t]))
        v0 = self.ins.vel_ecef_mps
        self.ins, _ = mechanize(self.ins, t, f, w, corr)
        self._disp += 0.5 * (v0 + self.ins.vel_ecef_mps) * float(dt.sum())
        self._advance_clock(float(dt.sum()))
        self._acc_f += ((f - self.bias_a) * dt[:, None]).sum(axis=0)
        self._acc_dt += float(dt.sum())
        self._last_w = (w - self.bias_g).mean(axis=0)

    def _advance_clock(self, dt_s: float) -> None:
        """Move the nominal clock biases with the drift estimate over ``dt_s`` (the state model of
        ``error_model``: ḃ = d), so that the nominal clock stays at the INS time like P does."""
        step = self.clock.drift_mps * dt_s
        self.clock.bias_gps_m += step
        self.clock.bias_gal_m += step

    def shift_clock(self, delta_m: float) -> None:
        """The receiver clock was stepped (e.g. steered by the scalar receiver's own fix): every later
        pseudorange of both systems moves by ``delta_m``; the nominal biases follow exactly."""
        if self.ins is None:
            return
        self.clock.bias_gps_m += delta_m
        self.clock.bias_gal_m += delta_m

    def _propagate(self) -> None:
        dt = self.ins.t_gps_s - self._t_prop
        if dt <= _TOL_S:
            return
        f_mean = self._acc_f / self._acc_dt if self._acc_dt > 0 else np.zeros(3)
        F = error_dynamics(self.ins.pos_ecef_m, self.ins.C_b_e, f_mean, self.noise)
        phi, qd = discretize(F, noise_input(self.ins.C_b_e), self._q_psd, dt)
        self.kf.predict(phi, qd)
        self._t_prop = self.ins.t_gps_s
        self._acc_f, self._acc_dt = np.zeros(3), 0.0

    # ------------------------------------------------------------------ updates
    def _apply(self, block: MeasurementBlock) -> np.ndarray:
        """Propagate P to the state time, update with ``block``, feed the correction back."""
        if block.size == 0:
            return np.zeros(0, dtype=bool)
        self._propagate()
        res = self.kf.update(block.innovation, block.H, block.r_var)
        if np.any(res.accepted):
            kinds = {block.kinds[i] for i in np.flatnonzero(res.accepted)}
            if kinds & _GNSS_KINDS:
                self.t_last_gnss_s = self.ins.t_gps_s
            if kinds & _DR_AIDING_KINDS:
                self.t_last_aiding_s = self.ins.t_gps_s
            self._correct(res.dx)
        return res.accepted

    def fix_validity(self, t_gps_s: float, sigma_h_m: float) -> tuple[bool, str]:
        """Is the solution at ``t_gps_s`` a positioning fix? (``fusion.tc_fix.fix_validity``: free
        inertial coasting is dead reckoning, not a fix.) Returns (valid, reason if not)."""
        return fix_validity(
            self.cfg, self.multisensor, t_gps_s, self.t_last_gnss_s, self.t_last_aiding_s, sigma_h_m
        )

    def _correct(self, dx: np.ndarray) -> None:
        yaw0 = self._yaw()
        ins = self.ins
        self.ins = InsState(
            ins.t_gps_s, ins.pos_ecef_m + dx[POS], ins.vel_ecef_mps + dx[VEL], so3_exp(dx[ATT]) @ ins.C_b_e
        )
        self.bias_a = self.bias_a + dx[BA]
        self.bias_g = self.bias_g + dx[BG]
        self.clock = ClockState(
            self.clock.bias_gps_m + dx[CLK_GPS],
            self.clock.bias_gal_m + dx[CLK_GAL],
            self.clock.drift_mps + dx[DRIFT],
        )
        self.aid.shift_reference_yaw(self._yaw() - yaw0)

    def _refresh_ned(self) -> None:
        """Local north/east/down axes (rows, ECEF), recomputed after 10 m of travel."""
        pos = self.ins.pos_ecef_m
        if self._ned_at is not None and float(np.sum((pos - self._ned_at) ** 2)) < 100.0:
            return
        lat, lon, _ = ecef_to_geodetic(pos)
        r = rot_ecef_to_enu(lat, lon)
        self._ned = np.stack([r[1], r[0], -r[2]])
        self._ned_at = pos.copy()

    def _yaw(self) -> float:
        x_b = self.ins.C_b_e[:, 0]
        return float(np.arctan2(self._ned[1] @ x_b, self._ned[0] @ x_b))

    def _aiding_until(self, t: float, hold_at_t: bool = False) -> list[MeasurementBlock]:
        """Apply the odometer, visual and NHC/ZUPT updates stamped up to ``t`` in time order, one
        batch update per time stamp. With ``hold_at_t`` the rows stamped at ``t`` itself are returned
        instead, for the caller to stack with its own (the GNSS rows of the same epoch)."""
        for t_ev, group in self.aid.due(t):
            if t_ev < self.ins.t_gps_s - 0.5 / self.cfg.filter_rate_hz:
                continue  # arrived too late
            self._advance(t_ev)
            ctx = aiding.NavContext(self.ins, self._ned[2], self._yaw(), self._last_w)
            blocks = self.aid.blocks(t_ev, group, ctx)
            if hold_at_t and t_ev >= t - _TOL_S:
                return blocks
            self._apply(stack_blocks(blocks))
        return []

    # ------------------------------------------------------------------ output
    def _fix(self, t: float, block: MeasurementBlock, used: np.ndarray) -> Fix:
        valid, self.invalid_reason = self.fix_validity(t, horizontal_sigma_m(self.kf.P, self._ned))
        return solution_fix(t, self.ins, self.clock, valid, block, used, self._ned)


def build_tc(config: TcConfig | Mapping | None = None, nav=None) -> TcNavigator:
    """The ``tc`` navigator (GNSS/INS). ``nav``: NavData or a mapping PRN → ephemeris."""
    if nav is None:
        raise ConfigError("tc needs broadcast ephemerides (nav): none were given")
    return TcNavigator(tc_config_from(config), nav, multisensor=False)


def build_tc_ms(config: TcConfig | Mapping | None = None, nav=None) -> TcNavigator:
    """The ``tc-ms`` navigator (GNSS/INS + odometer + non-holonomic + visual)."""
    if nav is None:
        raise ConfigError("tc-ms needs broadcast ephemerides (nav): none were given")
    return TcNavigator(tc_config_from(config), nav, multisensor=True)
