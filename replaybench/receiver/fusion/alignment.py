"""Static coarse alignment: levelling from the mean specific force, gyrocompassing for heading
(Groves §5.6.2–5.6.3), or an externally given heading for gyros too noisy to see Earth rate.

At rest the accelerometers measure f_b = C_n_b (0, 0, −g) and the gyros ω_b = C_n_b ω_ie_n with
ω_ie_n = ω_ie (cos L, 0, −sin L). Levelling gives roll and pitch from f_b; rotating ω_b back
through roll and pitch gives (ω_ie cos L cos ψ, −ω_ie cos L sin ψ, ·), hence ψ. A gyro bias b
perpendicular to north tilts the heading by about b / (ω_ie cos L) rad."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from replaybench.core.errors import ConfigError, InputFormatError
from replaybench.core.frames import ecef_to_geodetic
from replaybench.core.rotations import euler_to_dcm, ned_to_ecef_dcm
from replaybench.receiver.fusion.ins import InsState

__all__ = ["AlignmentResult", "level", "gyrocompass", "align_static", "initial_state"]


@dataclass(frozen=True, slots=True)
class AlignmentResult:
    """Body→NED attitude from a static alignment [rad]; ``heading_source`` is
    ``"gyrocompass"`` or ``"given"``."""

    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    heading_source: str

    def c_b_n(self) -> np.ndarray:
        return euler_to_dcm(self.roll_rad, self.pitch_rad, self.yaw_rad)


def level(f_b_mean_mps2: np.ndarray) -> tuple[float, float]:
    """Roll and pitch [rad] from the mean body specific force (3,) at rest (Groves eq. 5.101)."""
    fx, fy, fz = (float(x) for x in f_b_mean_mps2)
    return float(np.arctan2(-fy, -fz)), float(np.arctan2(fx, np.hypot(fy, fz)))


def gyrocompass(w_b_mean_radps: np.ndarray, roll_rad: float, pitch_rad: float) -> float:
    """Heading [rad] from the mean body angular rate (3,) at rest, given roll and pitch (eq. 5.103)."""
    cr, sr, cp, sp = np.cos(roll_rad), np.sin(roll_rad), np.cos(pitch_rad), np.sin(pitch_rad)
    wx, wy, wz = (float(x) for x in w_b_mean_radps)
    h_x = cp * wx + sp * sr * wy + sp * cr * wz
    h_y = cr * wy - sr * wz
    return float(np.arctan2(-h_y, h_x))


def align_static(
    f_b_mps2: np.ndarray, w_b_radps: np.ndarray, heading_rad: float | None = None
) -> AlignmentResult:
    """Coarse alignment from IMU rows (N, 3) recorded at rest.

    ``heading_rad`` None → gyrocompass (tactical-grade gyros); a value → use it (consumer MEMS,
    whose bias of ~10 deg/h and more swamps the 10 deg/h horizontal Earth rate)."""
    f = np.asarray(f_b_mps2, dtype=float)
    w = np.asarray(w_b_radps, dtype=float)
    if f.ndim != 2 or f.shape[1] != 3 or f.shape[0] == 0 or w.shape != f.shape:
        raise InputFormatError(
            f"alignment needs matching (N, 3) IMU arrays with N > 0, got {f.shape}, {w.shape}"
        )
    roll, pitch = level(f.mean(axis=0))
    if heading_rad is not None:
        if not np.isfinite(heading_rad):
            raise ConfigError(f"heading_rad must be finite, got {heading_rad}")
        return AlignmentResult(roll, pitch, float(heading_rad), "given")
    return AlignmentResult(roll, pitch, gyrocompass(w.mean(axis=0), roll, pitch), "gyrocompass")


def initial_state(
    t_gps_s: float, pos_ecef_m: np.ndarray, alignment: AlignmentResult, vel_ecef_mps: np.ndarray | None = None
) -> InsState:
    """INS state at rest (or with the given velocity) from an alignment and a known position."""
    pos = np.asarray(pos_ecef_m, dtype=float)
    lat, lon, _ = ecef_to_geodetic(pos)
    c_n_e = ned_to_ecef_dcm(np.radians(lat), np.radians(lon))
    vel = np.zeros(3) if vel_ecef_mps is None else np.asarray(vel_ecef_mps, dtype=float)
    return InsState(float(t_gps_s), pos.copy(), vel.copy(), c_n_e @ alignment.c_b_n())
