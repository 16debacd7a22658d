"""Rotation helpers shared by the mechanization, the IMU simulator and the filters.

Conventions (Groves, *Principles of GNSS, Inertial and Multisensor Integrated Navigation
Systems*, 2nd ed., §2.2): ``C_b_e`` is the DCM that maps body-frame vectors into ECEF
(v_e = C_b_e @ v_b); Euler angles are body→NED roll φ, pitch θ, yaw ψ with
C_b_n = R_z(ψ) R_y(θ) R_x(φ). Every function is vectorised over leading axes."""

from __future__ import annotations

import math

import numpy as np

from replaybench.core.constants import OMEGA_E_DOT_RADPS

__all__ = [
    "skew",
    "so3_exp",
    "so3_log",
    "rot_z",
    "euler_to_dcm",
    "dcm_to_euler",
    "ned_to_ecef_dcm",
    "OMEGA_IE_E_RADPS",
]

OMEGA_IE_E_RADPS = np.array([0.0, 0.0, OMEGA_E_DOT_RADPS])  # Earth rate in ECEF [rad/s]


def skew(v: np.ndarray) -> np.ndarray:
    """Skew-symmetric (cross-product) matrix [v×], shape (..., 3) → (..., 3, 3)."""
    v = np.asarray(v, dtype=float)
    z = np.zeros(v.shape[:-1])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return np.stack(
        [
            np.stack([z, -w, y], axis=-1),
            np.stack([w, z, -x], axis=-1),
            np.stack([-y, x, z], axis=-1),
        ],
        axis=-2,
    )


def so3_exp(phi: np.ndarray) -> np.ndarray:
    """Rotation vector (..., 3) → DCM (..., 3, 3) by Rodrigues' formula (Groves eq. 2.45),
    with Taylor series for the coefficients below 1e-4 rad so tiny Earth-rate steps stay exact."""
    phi = np.asarray(phi, dtype=float)
    if phi.shape == (3,):
        return _so3_exp_one(phi)
    th2 = np.sum(phi * phi, axis=-1)
    th = np.sqrt(th2)
    small = th < 1e-4
    safe = np.where(small, 1.0, th)
    a = np.where(small, 1.0 - th2 / 6.0 + th2 * th2 / 120.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - th2 / 24.0 + th2 * th2 / 720.0, (1.0 - np.cos(safe)) / (safe * safe))
    K = skew(phi)
    eye = np.broadcast_to(np.eye(3), K.shape)
    return eye + a[..., None, None] * K + b[..., None, None] * (K @ K)


def _so3_exp_one(phi: np.ndarray) -> np.ndarray:
    """``so3_exp`` of one rotation vector (the filter's corrections): the same formula with scalar
    maths, K² = φφᵀ − θ² I."""
    x, y, z = float(phi[0]), float(phi[1]), float(phi[2])
    th2 = x * x + y * y + z * z
    if th2 < 1e-8:
        a, b = 1.0 - th2 / 6.0 + th2 * th2 / 120.0, 0.5 - th2 / 24.0 + th2 * th2 / 720.0
    else:
        th = math.sqrt(th2)
        a, b = math.sin(th) / th, (1.0 - math.cos(th)) / th2
    return np.array(
        [
            [1.0 + b * (x * x - th2), -a * z + b * x * y, a * y + b * x * z],
            [a * z + b * x * y, 1.0 + b * (y * y - th2), -a * x + b * y * z],
            [-a * y + b * x * z, a * x + b * y * z, 1.0 + b * (z * z - th2)],
        ]
    )


def so3_log(C: np.ndarray) -> np.ndarray:
    """DCM (..., 3, 3) → rotation vector (..., 3), angle in [0, π).

    The angle comes from atan2(|vee(C − Cᵀ)|/2, (tr C − 1)/2), which keeps full relative
    precision for the 1e-7 rad increments of Earth rate at 400 Hz (arccos would not)."""
    C = np.asarray(C, dtype=float)
    v = 0.5 * np.stack(
        [C[..., 2, 1] - C[..., 1, 2], C[..., 0, 2] - C[..., 2, 0], C[..., 1, 0] - C[..., 0, 1]], axis=-1
    )
    s = np.linalg.norm(v, axis=-1)
    c = 0.5 * (np.trace(C, axis1=-2, axis2=-1) - 1.0)
    th = np.arctan2(s, c)
    small = s < 1e-12
    factor = np.where(small, 1.0 + th * th / 6.0, th / np.where(small, 1.0, s))
    return factor[..., None] * v


def rot_z(angle_rad) -> np.ndarray:
    """R_z(α) = [[cos α, −sin α, 0], [sin α, cos α, 0], [0, 0, 1]], shape (..., 3, 3)."""
    a = np.asarray(angle_rad, dtype=float)
    c, s, o, z = np.cos(a), np.sin(a), np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def euler_to_dcm(roll_rad, pitch_rad, yaw_rad) -> np.ndarray:
    """Body→NED DCM C_b_n = R_z(ψ) R_y(θ) R_x(φ) (Groves eq. 2.22), shape (..., 3, 3)."""
    r, p, y = (np.asarray(a, dtype=float) for a in (roll_rad, pitch_rad, yaw_rad))
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.stack(
        [
            np.stack([cp * cy, -cr * sy + sr * sp * cy, sr * sy + cr * sp * cy], -1),
            np.stack([cp * sy, cr * cy + sr * sp * sy, -sr * cy + cr * sp * sy], -1),
            np.stack([-sp, sr * cp, cr * cp], -1),
        ],
        -2,
    )


def dcm_to_euler(C_b_n: np.ndarray) -> np.ndarray:
    """Body→NED DCM (..., 3, 3) → (roll, pitch, yaw) [rad], shape (..., 3), yaw in (−π, π]."""
    C = np.asarray(C_b_n, dtype=float)
    roll = np.arctan2(C[..., 2, 1], C[..., 2, 2])
    pitch = -np.arcsin(np.clip(C[..., 2, 0], -1.0, 1.0))
    yaw = np.arctan2(C[..., 1, 0], C[..., 0, 0])
    return np.stack([roll, pitch, yaw], axis=-1)


def ned_to_ecef_dcm(lat_rad, lon_rad) -> np.ndarray:
    """C_n_e: NED → ECEF DCM at geodetic latitude/longitude [rad] (Groves eq. 2.150 transposed)."""
    la, lo = np.asarray(lat_rad, dtype=float), np.asarray(lon_rad, dtype=float)
    sl, cl, so, co = np.sin(la), np.cos(la), np.sin(lo), np.cos(lo)
    return np.stack(
        [
            np.stack([-sl * co, -so, -cl * co], -1),
            np.stack([-sl * so, co, -cl * so], -1),
            np.stack([cl, np.zeros_like(cl), -sl], -1),
        ],
        -2,
    )
