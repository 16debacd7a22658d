"""Gravity in ECEF: WGS-84 gravitational attraction to J2 plus the centrifugal term.

``gravity_ecef`` is what a stationary accelerometer reacts against (f = −g at rest), i.e. the
attraction of the Earth plus the centrifugal acceleration of the rotating ECEF frame
(Groves §2.4.7, eqs. 2.133 and 2.142). ``somigliana_gravity_mps2`` is the closed-form WGS-84
normal gravity on the ellipsoid (NIMA TR8350.2 eq. 4-1) with the free-air height term, used as
an independent check of the vector model."""

from __future__ import annotations

import numpy as np

from replaybench.core.constants import OMEGA_E_DOT_RADPS, WGS84_A_M, WGS84_E2, WGS84_F

__all__ = ["MU_WGS84_M3PS2", "J2_WGS84", "gravitation_ecef", "gravity_ecef", "somigliana_gravity_mps2"]

MU_WGS84_M3PS2 = 3.986004418e14  # WGS-84 Earth gravitational constant GM [m^3/s^2], TR8350.2 Table 3.1
J2_WGS84 = 1.082627e-3  # WGS-84 second zonal harmonic [-] (Groves eq. 2.142)
_GAMMA_E_MPS2 = 9.7803253359  # normal gravity at the equator [m/s^2], TR8350.2 Table 3.4
_K_SOMIGLIANA = 0.00193185265241  # Somigliana constant k [-], TR8350.2 Table 3.4
_WGS84_B_M = WGS84_A_M * np.sqrt(1.0 - WGS84_E2)  # semi-minor axis [m]
_GM_RATIO_M = OMEGA_E_DOT_RADPS**2 * WGS84_A_M**2 * _WGS84_B_M / MU_WGS84_M3PS2  # m of TR8350.2 [-]


def gravitation_ecef(pos_ecef_m: np.ndarray) -> np.ndarray:
    """Gravitational acceleration γ [m/s^2] at ECEF positions (..., 3), J2 model (Groves eq. 2.142)."""
    r = np.asarray(pos_ecef_m, dtype=float)
    rn2 = np.sum(r * r, axis=-1)
    rn = np.sqrt(rn2)
    zr2 = r[..., 2] ** 2 / rn2
    k = 1.5 * J2_WGS84 * WGS84_A_M**2 / rn2
    scale = -MU_WGS84_M3PS2 / (rn2 * rn)
    gx = scale * r[..., 0] * (1.0 + k * (1.0 - 5.0 * zr2))
    gy = scale * r[..., 1] * (1.0 + k * (1.0 - 5.0 * zr2))
    gz = scale * r[..., 2] * (1.0 + k * (3.0 - 5.0 * zr2))
    return np.stack([gx, gy, gz], axis=-1)


def gravity_ecef(pos_ecef_m: np.ndarray) -> np.ndarray:
    """Gravity g = γ − Ω_ie Ω_ie r [m/s^2] at ECEF positions (..., 3) (Groves eq. 2.133)."""
    r = np.asarray(pos_ecef_m, dtype=float)
    g = gravitation_ecef(r)
    w2 = OMEGA_E_DOT_RADPS**2
    return g + np.stack([w2 * r[..., 0], w2 * r[..., 1], np.zeros(r.shape[:-1])], axis=-1)


def somigliana_gravity_mps2(lat_deg, h_m=0.0) -> np.ndarray:
    """Magnitude of WGS-84 normal gravity [m/s^2] at geodetic latitude and ellipsoidal height.

    Somigliana's formula on the ellipsoid (TR8350.2 eq. 4-1) times the second-order free-air
    correction of TR8350.2 eq. 4-3."""
    sl2 = np.sin(np.radians(np.asarray(lat_deg, dtype=float))) ** 2
    g0 = _GAMMA_E_MPS2 * (1.0 + _K_SOMIGLIANA * sl2) / np.sqrt(1.0 - WGS84_E2 * sl2)
    h = np.asarray(h_m, dtype=float)
    lin = 2.0 / WGS84_A_M * (1.0 + WGS84_F + _GM_RATIO_M - 2.0 * WGS84_F * sl2)
    corr = 1.0 - lin * h + 3.0 * h * h / WGS84_A_M**2
    return g0 * corr
