"""The tightly coupled navigators ``tc`` and ``tc-ms``: an 18-state error-state EKF over the ECEF
INS (``fusion.ins``) with GNSS pseudorange/pseudorange-rate updates, plus odometer, non-holonomic,
zero-velocity and visual updates in the multi-sensor mode.

Timing: IMU rows (400 Hz) are mechanized by the numba kernel in chunks; the covariance is
propagated every 1/``filter_rate_hz`` (50 Hz) and before each update. Each update is closed
loop: the error estimate corrects position, velocity, attitude (C ← exp([ψ×]) C), the IMU bias
estimates and the clock, and the error state restarts at zero. Aiding rows are applied at their
own time stamps, GNSS at the epoch times; one ``Fix`` is output per GNSS epoch.

Initialisation: SPP (``receiver.pvt.solve_pvt``) fixes are output until the vehicle moves
faster than ``heading_init_speed_mps`` (or at once with ``initial_heading_deg``); then the INS
starts at the SPP position/velocity, roll and pitch from levelling over the IMU rows recorded
while the SPP speed was below ``rest_speed_mps`` (``fusion.alignment``), heading from the SPP
velocity, gyro biases from the rest mean minus the Earth rate, and the SPP clock."""

from __future__ import annotations

import logging
from collections.abc import Iterable, Iterator, Mapping, Sequence

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from replaybench.core.errors import ConfigError
from replaybench.core.frames import ecef_to_geodetic, rot_ecef_to_enu
from replaybench.core.records import Fix, Observation
from replaybench.core.rotations import OMEGA_IE_E_RADPS, so3_exp
from replaybench.core.sensors import IMU_DTYPE
from replaybench.receiver.config import PvtConfig
from replaybench.receiver.fusion import aiding
from replaybench.receiver.fusion.alignment import AlignmentResult, initial_state, level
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
    ProcessNoise,
    error_dynamics,
    noise_input,
    noise_psd,
)
from replaybench.receiver.fusion.gnss_updates import (
    GALILEO_PRN_OFFSET,
    ClockState,
    GnssMeasurementConfig,
    MeasurementBlock,
    SatelliteSource,
    antenna_state,
    gnss_measurements,
    spp_fix,
    stack_blocks,
)
from replaybench.receiver.fusion.ins import ImuCorrection, InsState, mechanize

__all__ = ["TcConfig", "TcNavigator", "tc_config_from", "build_tc", "build_tc_ms"]

_LOG = logging.getLogger(__name__)
_TOL_S = 1e-6  # time-stamp tolerance [s]
_INIT_WINDOW_S = 1.0  # SPP velocities averaged for rest detection and the initial heading [s]
_MAX_SPAN_S = 5.0  # ... at least three of them, spanning at most this (low output rates) [s]
_REST_KEEP_S = 60.0  # levelling and gyro bias use at most the last minute at rest [s]
_REST_GYRO_SIGMA_RADPS = (
    5.0e-5  # gyro bias left after the rest estimate: drift, Earth-rate projection [rad/s]
)
_GNSS_KINDS = frozenset({"pr", "prr", "cprr"})  # rows that make a solution a GNSS(-aided) one
# aiding rows that observe the speed along the track, i.e. bound the dead-reckoning drift; NHC, ZARU
# and visual heading change only constrain the lateral/vertical velocity and the attitude
_DR_AIDING_KINDS = frozenset({"odometer", "zupt", "visual_translation"})


class TcConfig(BaseModel):
    """Error-state EKF settings. Defaults fit the consumer-MEMS grade of ``synth.imu`` (white-noise
    densities a little above the datasheet to absorb unmodelled scale-factor errors) and a TCXO."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    filter_rate_hz: float = Field(50.0, gt=0.0, le=1000.0)  # covariance propagation rate
    gnss: GnssMeasurementConfig = GnssMeasurementConfig()
    gate_probability: float = Field(1e-4, gt=0.0, lt=1.0)  # per-row chi-square gate (false rejection)
    accel_noise_density_mps2_rthz: float = Field(8.0e-4, gt=0.0)
    gyro_noise_density_radps_rthz: float = Field(3.0e-4, gt=0.0)
    accel_bias_sigma_mps2: float = Field(1.0e-2, gt=0.0)
    accel_bias_corr_time_s: float = Field(300.0, gt=0.0)
    gyro_bias_sigma_radps: float = Field(5.0e-4, gt=0.0)
    gyro_bias_corr_time_s: float = Field(300.0, gt=0.0)
    clock_phase_psd_m2ps: float = Field(0.1, gt=0.0)
    clock_freq_psd_m2ps3: float = Field(0.1, gt=0.0)
    init_pos_sigma_m: float = Field(5.0, gt=0.0)
    init_pos_sigma_gnss_fix_m: float = Field(0.5, gt=0.0)  # ... on the receiver's (carrier-smoothed) fix
    init_vel_sigma_mps: float = Field(0.3, gt=0.0)
    init_roll_pitch_sigma_deg: float = Field(1.0, gt=0.0)
    init_heading_sigma_deg: float = Field(10.0, gt=0.0)
    init_clock_bias_sigma_m: float = Field(10.0, gt=0.0)
    init_clock_drift_sigma_mps: float = Field(1.0, gt=0.0)
    init_gal_clock_sigma_m: float = Field(300.0, gt=0.0)  # Galileo time offset unknown a priori
    heading_init_speed_mps: float = Field(0.5, gt=0.0)
    rest_speed_mps: float = Field(0.15, gt=0.0)
    initial_heading_deg: float | None = Field(None, ge=-360.0, le=360.0)  # known heading: start at once
    wls: PvtConfig = PvtConfig()  # the SPP used before the filter is initialised
    valid_sigma_h_m: float = Field(25.0, gt=0.0)  # a fix is valid while the horizontal 1σ is below
    # ... and while it is not free inertial: a GNSS update accepted within this (about one 1-Hz epoch),
    max_inertial_coast_s: float = Field(1.5, ge=0.0)
    # ... or (multi-sensor modes) an odometer / ZUPT / visual-translation update within this
    max_aiding_age_s: float = Field(2.0, ge=0.0)
    clock_jump_m: float = Field(1000.0, gt=0.0)  # a common pseudorange step above this is a clock jump
    clock_jump_spread_m: float = Field(100.0, gt=0.0)  # ... when all innovations agree within this
    use_carrier_rate: bool = True  # time-differenced carrier phase rows (fusion.carrier_rate)
    carrier_rate_sigma_mps: float = Field(0.02, gt=0.0)
    use_odometer: bool = True  # multi-sensor updates (tc-ms / utc-ms only)
    use_nhc: bool = True
    use_zero_velocity: bool = True
    use_visual: bool = True
    odometer_noise_mps: float = Field(0.05, gt=0.0)
    odometer_scale_sigma: float = Field(0.01, ge=0.0)
    nhc_rate_hz: float = Field(10.0, gt=0.0, le=1000.0)
    nhc_sigma_mps: float = Field(0.05, gt=0.0)
    zupt_sigma_mps: float = Field(0.02, gt=0.0)
    zaru_sigma_radps: float = Field(2.0e-3, gt=0.0)
    visual_heading_sigma_rad: float = Field(0.003, gt=0.0)
    visual_translation_sigma_m: float = Field(0.03, gt=0.0)

    def aiding_params(self) -> aiding.AidingParams:
        return aiding.AidingParams(
            self.use_odometer,
            self.use_nhc,
            self.use_zero_velocity,
            self.use_visual,
            self.odometer_noise_mps,
            self.odometer_scale_sigma,
            self.nhc_rate_hz,
            self.nhc_sigma_mps,
            self.zupt_sigma_mps,
            self.zaru_sigma_radps,
            self.visual_heading_sigma_rad,
            self.visual_translation_sigma_m,
        )

    def process_noise(self) -> ProcessNoise:
        return ProcessNoise(
            self.accel_noise_density_mps2_rthz,
            self.gyro_noise_density_radps_rthz,
            self.accel_bias_sigma_mps2,
            self.accel_bias_corr_time_s,
            self.gyro_bias_sigma_radps,
            self.gyro_bias_corr_time_s,
            self.clock_phase_psd_m2ps,
            self.clock_freq_psd_m2ps3,
        )


def tc_config_from(config: TcConfig | Mapping | None) -> TcConfig:
    """A TcConfig from a model, a mapping of fields (validated, errors name the field) or None."""
    if config is None:
        return TcConfig()
    if isinstance(config, TcConfig):
        return config
    if not isinstance(config, Mapping):
        raise ConfigError(f"tc configuration must be a mapping of fields, got {type(config).__name__}")
    try:
        return TcConfig.model_validate(dict(config))
    except ValidationError as exc:
        parts = [
            f"{'.'.join(str(x) for x in e['loc']) or 'tc'}: {e['msg']} (got {e.get('input')!r})"
            for e in exc.errors()
        ]
        raise ConfigError("invalid tc configuration: " + "; ".join(parts)) from None


def _imu_arrays(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    f = np.stack([rows[f"f_{a}_mps2"] for a in "xyz"], axis=-1)
    w = np.stack([rows[f"w_{a}_radps"] for a in "xyz"], axis=-1)
    return rows["t_gps_s"], f, w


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
        self._rest: list[tuple[float, np.ndarray, np.ndarray, int]] = []  # (t, Σf, Σω, n) at rest
        self._recent_vel: list[tuple[float, np.ndarray]] = []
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
        self._absorb_clock_jump(block)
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

    def _absorb_clock_jump(self, block: MeasurementBlock) -> None:
        """A receiver clock step (e.g. a millisecond jump or time steering) shifts every pseudorange
        of a system alike and would be gated out for good: when the median pseudorange innovation is
        beyond ``clock_jump_m`` and the innovations agree with it to ``clock_jump_spread_m``, move the
        clock bias by the median, re-open its variance and shift the innovations."""
        for system_gal in (False, True):
            rows = [
                i
                for i, (k, p) in enumerate(zip(block.kinds, block.prns, strict=True))
                if k == "pr" and (p > GALILEO_PRN_OFFSET) == system_gal
            ]
            if len(rows) < 4:
                continue
            nu = block.innovation[rows]
            step = float(np.median(nu))
            if abs(step) < self.cfg.clock_jump_m or np.max(np.abs(nu - step)) > self.cfg.clock_jump_spread_m:
                continue
            idx = CLK_GAL if system_gal else CLK_GPS
            if system_gal:
                self.clock.bias_gal_m += step
            else:
                self.clock.bias_gps_m += step
            block.innovation[rows] -= step
            self.kf.P[idx, :] = 0.0
            self.kf.P[:, idx] = 0.0
            self.kf.P[idx, idx] = self.cfg.init_clock_bias_sigma_m**2
            _LOG.info("receiver clock step of %.1f m absorbed (%s)", step, "Galileo" if system_gal else "GPS")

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
        if gnss_fix is not None and gnss_fix.valid and np.all(np.isfinite(gnss_fix.vel_ecef_mps)):
            fix = gnss_fix
        else:
            fix = spp_fix(obs, t, self.source, self.cfg.wls, self._x0)
        k = int(np.searchsorted(self._imu["t_gps_s"], t + _TOL_S, side="right"))
        seen, self._imu = self._imu[:k], self._imu[k:]
        if not fix.valid:
            return fix
        self._x0 = fix.ecef_m
        recent = [*self._recent_vel, (t, fix.vel_ecef_mps)]
        self._recent_vel = [
            r for k, r in enumerate(recent) if r[0] > t - _INIT_WINDOW_S or k >= len(recent) - 3
        ]
        v_mean = np.mean([v for _, v in self._recent_vel], axis=0)
        speed = float(np.linalg.norm(v_mean))
        if seen.size and speed < self.cfg.rest_speed_mps:
            _, f, w = _imu_arrays(seen)
            self._rest = [r for r in self._rest if r[0] > t - _REST_KEEP_S]
            self._rest.append((t, f.sum(axis=0), w.sum(axis=0), seen.size))
        span_s = t - self._recent_vel[0][0]
        moving = (
            speed >= self.cfg.heading_init_speed_mps and len(self._recent_vel) >= 3 and span_s <= _MAX_SPAN_S
        )
        if moving or self.cfg.initial_heading_deg is not None:
            # the averaged speed only detects motion; velocity and heading are this epoch's Doppler
            # velocity (an average over an accelerating start lags by up to 0.3 m/s on the kart)
            self._initialise(t, fix, seen, from_gnss_fix=fix is gnss_fix)
        return fix

    def _initialise(self, t: float, fix: Fix, recent: np.ndarray, from_gnss_fix: bool = False) -> None:
        lat, lon, _ = ecef_to_geodetic(fix.ecef_m)
        enu = rot_ecef_to_enu(lat, lon) @ fix.vel_ecef_mps
        if self.cfg.initial_heading_deg is not None:
            yaw = np.radians(self.cfg.initial_heading_deg)
        else:
            yaw = float(np.arctan2(enu[0], enu[1]))
        rest = [
            r for r in self._rest if r[0] < t - 2.0 * _INIT_WINDOW_S
        ]  # drop rows near the start of motion
        n_rest = sum(r[3] for r in rest)
        if n_rest:
            f_mean = sum(r[1] for r in rest) / n_rest
            w_mean = sum(r[2] for r in rest) / n_rest
        else:
            f_mean = _imu_arrays(recent)[1].mean(axis=0) if recent.size else np.array([0.0, 0.0, -9.8])
            w_mean = None
        roll, pitch = level(f_mean)
        vel = fix.vel_ecef_mps if np.linalg.norm(fix.vel_ecef_mps) >= self.cfg.rest_speed_mps else np.zeros(3)
        self.ins = initial_state(t, fix.ecef_m, AlignmentResult(roll, pitch, yaw, "gnss-velocity"), vel)
        gyro_sigma = self.cfg.gyro_bias_sigma_radps
        if w_mean is not None:  # at rest the gyros see the bias plus the Earth rate
            self.bias_g = w_mean - self.ins.C_b_e.T @ OMEGA_IE_E_RADPS
            dt_imu = float(np.median(np.diff(recent["t_gps_s"]))) if recent.size > 1 else 1.0 / 400.0
            rest_sigma = np.hypot(
                self.cfg.gyro_noise_density_radps_rthz / np.sqrt(n_rest * dt_imu), _REST_GYRO_SIGMA_RADPS
            )
            gyro_sigma = min(gyro_sigma, float(rest_sigma))
        self.clock = ClockState(fix.clock_bias_m, fix.clock_bias_m, fix.clock_drift_mps)
        pos_sigma = self.cfg.init_pos_sigma_gnss_fix_m if from_gnss_fix else self.cfg.init_pos_sigma_m
        P0 = self._initial_covariance(lat, lon, gyro_sigma, pos_sigma)
        self.kf = ErrorStateEkf(P0, gate_nis=self._gate)
        self._t_prop = t
        self.t_last_gnss_s = t  # the filter starts from this epoch's GNSS fix
        self.aid.start(t)
        self._refresh_ned()
        _LOG.debug("tc initialised at %.3f s: yaw %.1f deg, %d rest IMU rows", t, np.degrees(yaw), n_rest)

    def _initial_covariance(
        self, lat_deg: float, lon_deg: float, gyro_bias_sigma_radps: float, pos_sigma_m: float
    ) -> np.ndarray:
        c = self.cfg
        P = np.zeros((N_STATES, N_STATES))
        P[POS, POS] = np.eye(3) * pos_sigma_m**2
        P[VEL, VEL] = np.eye(3) * c.init_vel_sigma_mps**2
        r_enu = rot_ecef_to_enu(lat_deg, lon_deg)  # attitude σ in ENU axes: tilt about E, N; yaw about U
        rp, hd = np.radians(c.init_roll_pitch_sigma_deg), np.radians(c.init_heading_sigma_deg)
        P[ATT, ATT] = r_enu.T @ np.diag([rp**2, rp**2, hd**2]) @ r_enu
        P[BA, BA] = np.eye(3) * c.accel_bias_sigma_mps2**2
        P[BG, BG] = np.eye(3) * gyro_bias_sigma_radps**2
        P[CLK_GPS, CLK_GPS] = c.init_clock_bias_sigma_m**2
        P[CLK_GAL, CLK_GAL] = c.init_gal_clock_sigma_m**2
        P[CLK_GPS, CLK_GAL] = P[CLK_GAL, CLK_GPS] = 0.0
        P[DRIFT, DRIFT] = c.init_clock_drift_sigma_mps**2
        return P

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
        t, f, w = _imu_arrays(rows)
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
        """Is the solution at ``t_gps_s`` a positioning fix? Horizontal σ within ``valid_sigma_h_m``
        and either a GNSS update accepted within ``max_inertial_coast_s`` or (multi-sensor) a
        speed-observing aiding update within ``max_aiding_age_s``; free-inertial coasting is dead
        reckoning, not a fix (docs/fusion.md, "Fix validity"). Returns (valid, reason if not)."""
        c = self.cfg
        why = []
        gnss_age_s = t_gps_s - self.t_last_gnss_s
        aid_age_s = t_gps_s - self.t_last_aiding_s
        aided = self.multisensor and aid_age_s <= c.max_aiding_age_s + _TOL_S
        if not (gnss_age_s <= c.max_inertial_coast_s + _TOL_S or aided):
            coast = f"inertial coasting {gnss_age_s:.1f} s without GNSS"
            if self.multisensor:
                coast += (
                    f" and {aid_age_s:.1f} s without odometer/visual aiding"
                    if np.isfinite(aid_age_s)
                    else " and without odometer/visual aiding"
                )
            why.append(coast)
        if not sigma_h_m <= c.valid_sigma_h_m:
            why.append(f"horizontal sigma {sigma_h_m:.1f} m above valid_sigma_h_m {c.valid_sigma_h_m:g} m")
        return not why, "; ".join(why)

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
        pos = self.ins.pos_ecef_m + self.ins.vel_ecef_mps * (t - self.ins.t_gps_s)
        r = self._ned[:2]
        sigma_h = float(np.sqrt(np.trace(r @ self.kf.P[POS, POS] @ r.T)))
        valid, self.invalid_reason = self.fix_validity(t, sigma_h)
        pr = [i for i, k in enumerate(block.kinds) if k == "pr" and used[i]]
        prns = tuple(block.prns[i] for i in pr)
        pdop = hdop = vdop = float("nan")
        if len(pr) >= 4:
            g = np.c_[-block.H[pr][:, POS], np.ones(len(pr))]
            try:
                q = np.linalg.inv(g.T @ g)[:3, :3]
                enu = np.stack([self._ned[1], self._ned[0], -self._ned[2]])
                qe = enu @ q @ enu.T
                pdop, hdop, vdop = (
                    float(np.sqrt(np.trace(q))),
                    float(np.sqrt(qe[0, 0] + qe[1, 1])),
                    float(np.sqrt(qe[2, 2])),
                )
            except np.linalg.LinAlgError:
                pass
        return Fix(
            t,
            pos,
            self.ins.vel_ecef_mps.copy(),
            self.clock.bias_gps_m,
            self.clock.drift_mps,
            len(prns),
            valid,
            pdop,
            hdop,
            vdop,
            prns,
        )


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
