"""Start of the tightly coupled navigators: when the error-state EKF takes over from the snapshot
fixes, and the state and covariance it starts from.

Until then ``TcNavigator`` outputs SPP fixes (``fusion.snapshot_fix.spp_fix``, or the receiver's
own GNSS fix) and feeds each valid one to an :class:`InitWindow`. The filter starts once the vehicle
moves faster than ``heading_init_speed_mps`` (or at once with ``initial_heading_deg``): the INS at
the fix's position and velocity, roll and pitch from levelling over the IMU rows recorded while the
SPP speed was below ``rest_speed_mps`` (``fusion.alignment``), heading from the fix velocity, gyro
biases from the rest mean minus the Earth rate, and the fix's clock (:func:`filter_start`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from replaybench.core.frames import ecef_to_geodetic, rot_ecef_to_enu
from replaybench.core.records import Fix
from replaybench.core.rotations import OMEGA_IE_E_RADPS
from replaybench.receiver.fusion.alignment import AlignmentResult, initial_state, level
from replaybench.receiver.fusion.error_model import ATT, BA, BG, CLK_GAL, CLK_GPS, DRIFT, N_STATES, POS, VEL
from replaybench.receiver.fusion.gnss_updates import ClockState
from replaybench.receiver.fusion.ins import InsState, imu_arrays
from replaybench.receiver.fusion.tc_config import TcConfig

__all__ = ["InitWindow", "FilterStart", "filter_start", "initial_covariance"]

_INIT_WINDOW_S = 1.0  # SPP velocities averaged for rest detection and the initial heading [s]
_MAX_SPAN_S = 5.0  # ... at least three of them, spanning at most this (low output rates) [s]
_REST_KEEP_S = 60.0  # levelling and gyro bias use at most the last minute at rest [s]
_REST_GYRO_SIGMA_RADPS = (
    5.0e-5  # gyro bias left after the rest estimate: drift, Earth-rate projection [rad/s]
)


@dataclass(slots=True)
class InitWindow:
    """What the valid snapshot fixes before the start have shown: the recent velocities (motion
    detection) and the IMU sums over the epochs at rest (levelling, gyro bias)."""

    rest: list[tuple[float, np.ndarray, np.ndarray, int]] = field(default_factory=list)  # (t, Σf, Σω, n)
    recent_vel: list[tuple[float, np.ndarray]] = field(default_factory=list)  # (t, ECEF velocity)

    def observe(self, t: float, fix: Fix, seen: np.ndarray, cfg: TcConfig) -> bool:
        """Record the valid fix of epoch ``t`` and the IMU rows ``seen`` since the previous epoch;
        True when the filter can start (moving, or the heading is known)."""
        recent = [*self.recent_vel, (t, fix.vel_ecef_mps)]
        self.recent_vel = [
            r for k, r in enumerate(recent) if r[0] > t - _INIT_WINDOW_S or k >= len(recent) - 3
        ]
        v_mean = np.mean([v for _, v in self.recent_vel], axis=0)
        speed = float(np.linalg.norm(v_mean))
        if seen.size and speed < cfg.rest_speed_mps:
            _, f, w = imu_arrays(seen)
            self.rest = [r for r in self.rest if r[0] > t - _REST_KEEP_S]
            self.rest.append((t, f.sum(axis=0), w.sum(axis=0), seen.size))
        span_s = t - self.recent_vel[0][0]
        moving = (
            speed >= cfg.heading_init_speed_mps and len(self.recent_vel) >= 3 and span_s <= _MAX_SPAN_S
        )
        return moving or cfg.initial_heading_deg is not None


@dataclass(slots=True)
class FilterStart:
    """The navigator's state at the start of the filter."""

    ins: InsState
    gyro_bias_radps: np.ndarray  # (3,) body frame; zero without rest rows
    clock: ClockState
    P0: np.ndarray  # (18, 18) initial error covariance
    yaw_rad: float
    n_rest: int  # IMU rows at rest used for levelling and the gyro bias


def filter_start(
    cfg: TcConfig, window: InitWindow, t: float, fix: Fix, recent: np.ndarray, from_gnss_fix: bool = False
) -> FilterStart:
    """Start state at epoch ``t`` from its fix (velocity and heading are this epoch's: an average
    over an accelerating start lags by up to 0.3 m/s on the kart) and the IMU rows ``recent`` since
    the previous epoch (levelled over when there were no rest rows). ``from_gnss_fix``: the fix is
    the receiver's own (carrier-smoothed), so the position σ is ``init_pos_sigma_gnss_fix_m``."""
    lat, lon, _ = ecef_to_geodetic(fix.ecef_m)
    enu = rot_ecef_to_enu(lat, lon) @ fix.vel_ecef_mps
    if cfg.initial_heading_deg is not None:
        yaw = np.radians(cfg.initial_heading_deg)
    else:
        yaw = float(np.arctan2(enu[0], enu[1]))
    rest = [r for r in window.rest if r[0] < t - 2.0 * _INIT_WINDOW_S]  # drop rows near the start of motion
    n_rest = sum(r[3] for r in rest)
    if n_rest:
        f_mean = sum(r[1] for r in rest) / n_rest
        w_mean = sum(r[2] for r in rest) / n_rest
    else:
        f_mean = imu_arrays(recent)[1].mean(axis=0) if recent.size else np.array([0.0, 0.0, -9.8])
        w_mean = None
    roll, pitch = level(f_mean)
    vel = fix.vel_ecef_mps if np.linalg.norm(fix.vel_ecef_mps) >= cfg.rest_speed_mps else np.zeros(3)
    ins = initial_state(t, fix.ecef_m, AlignmentResult(roll, pitch, yaw, "gnss-velocity"), vel)
    gyro_bias, gyro_sigma = np.zeros(3), cfg.gyro_bias_sigma_radps
    if w_mean is not None:  # at rest the gyros see the bias plus the Earth rate
        gyro_bias = w_mean - ins.C_b_e.T @ OMEGA_IE_E_RADPS
        dt_imu = float(np.median(np.diff(recent["t_gps_s"]))) if recent.size > 1 else 1.0 / 400.0
        white_sigma = cfg.gyro_noise_density_radps_rthz / np.sqrt(n_rest * dt_imu)
        rest_sigma = np.hypot(white_sigma, _REST_GYRO_SIGMA_RADPS)
        gyro_sigma = min(gyro_sigma, float(rest_sigma))
    clock = ClockState(fix.clock_bias_m, fix.clock_bias_m, fix.clock_drift_mps)
    pos_sigma = cfg.init_pos_sigma_gnss_fix_m if from_gnss_fix else cfg.init_pos_sigma_m
    P0 = initial_covariance(cfg, lat, lon, gyro_sigma, pos_sigma)
    return FilterStart(ins, gyro_bias, clock, P0, float(yaw), n_rest)


def initial_covariance(
    cfg: TcConfig, lat_deg: float, lon_deg: float, gyro_bias_sigma_radps: float, pos_sigma_m: float
) -> np.ndarray:
    """P0 (18, 18): diagonal blocks from the ``init_*`` σ of ``cfg``; the attitude σ is given in
    ENU axes (tilt about east and north, heading about up) and rotated to ECEF."""
    P = np.zeros((N_STATES, N_STATES))
    P[POS, POS] = np.eye(3) * pos_sigma_m**2
    P[VEL, VEL] = np.eye(3) * cfg.init_vel_sigma_mps**2
    r_enu = rot_ecef_to_enu(lat_deg, lon_deg)
    rp, hd = np.radians(cfg.init_roll_pitch_sigma_deg), np.radians(cfg.init_heading_sigma_deg)
    P[ATT, ATT] = r_enu.T @ np.diag([rp**2, rp**2, hd**2]) @ r_enu
    P[BA, BA] = np.eye(3) * cfg.accel_bias_sigma_mps2**2
    P[BG, BG] = np.eye(3) * gyro_bias_sigma_radps**2
    P[CLK_GPS, CLK_GPS] = cfg.init_clock_bias_sigma_m**2
    P[CLK_GAL, CLK_GAL] = cfg.init_gal_clock_sigma_m**2
    P[CLK_GPS, CLK_GAL] = P[CLK_GAL, CLK_GPS] = 0.0
    P[DRIFT, DRIFT] = cfg.init_clock_drift_sigma_mps**2
    return P
