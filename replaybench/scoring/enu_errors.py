"""Position and velocity errors in the local East-North-Up frame of the reference position."""

from __future__ import annotations

import numpy as np

from replaybench.core.frames import ecef_to_geodetic

__all__ = ["enu_errors", "rotate_to_enu"]


def enu_errors(est_ecef: np.ndarray, ref_ecef: np.ndarray) -> np.ndarray:
    """(est − ref) rotated into ENU at each reference point. Shapes (n, 3) → (n, 3) [m or m/s].

    The rotation is taken at the *reference* position of each epoch, so HPE is the horizontal
    distance in the East-North plane of the truth (REFERENCE.md, positioning metrics)."""
    est = np.asarray(est_ecef, dtype=float).reshape(-1, 3)
    ref = np.asarray(ref_ecef, dtype=float).reshape(-1, 3)
    if est.shape[0] == 0:
        return np.zeros((0, 3))
    geo = ecef_to_geodetic(ref)
    return rotate_to_enu(est - ref, geo[:, 0], geo[:, 1])


def rotate_to_enu(d_ecef: np.ndarray, lat_deg: np.ndarray, lon_deg: np.ndarray) -> np.ndarray:
    """Rotate ECEF difference vectors (n, 3) into ENU at per-row latitude/longitude [deg]."""
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    dx, dy, dz = d_ecef[:, 0], d_ecef[:, 1], d_ecef[:, 2]
    e = -so * dx + co * dy
    n = -sl * co * dx - sl * so * dy + cl * dz
    u = cl * co * dx + cl * so * dy + sl * dz
    return np.stack([e, n, u], axis=1)
