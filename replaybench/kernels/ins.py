"""numba twin of ``replaybench.receiver.fusion.ins.mechanize_reference`` (ECEF strapdown
mechanization, Groves §5.2). Same arguments and results; the parity test is
tests/receiver/fusion/test_ins.py."""

from __future__ import annotations

import numpy as np
from numba import njit

from replaybench.kernels.config import JIT_EXACT

__all__ = ["mechanize_kernel"]

_OMEGA = 7.2921151467e-5  # WGS-84 Earth rotation rate [rad/s] (core.constants.OMEGA_E_DOT_RADPS)
_MU = 3.986004418e14  # WGS-84 GM [m^3/s^2] (core.gravity.MU_WGS84_M3PS2)
_J2 = 1.082627e-3  # WGS-84 J2 [-]
_A = 6378137.0  # WGS-84 semi-major axis [m]


@njit(**JIT_EXACT)
def _gravity(x, y, z, out):
    rn2 = x * x + y * y + z * z
    rn = np.sqrt(rn2)
    zr2 = z * z / rn2
    k = 1.5 * _J2 * _A * _A / rn2
    scale = -_MU / (rn2 * rn)
    w2 = _OMEGA * _OMEGA
    out[0] = scale * x * (1.0 + k * (1.0 - 5.0 * zr2)) + w2 * x
    out[1] = scale * y * (1.0 + k * (1.0 - 5.0 * zr2)) + w2 * y
    out[2] = scale * z * (1.0 + k * (3.0 - 5.0 * zr2))


@njit(**JIT_EXACT)
def _exp(px, py, pz, R):
    th2 = px * px + py * py + pz * pz
    th = np.sqrt(th2)
    if th < 1e-4:
        a = 1.0 - th2 / 6.0 + th2 * th2 / 120.0
        b = 0.5 - th2 / 24.0 + th2 * th2 / 720.0
    else:
        a = np.sin(th) / th
        b = (1.0 - np.cos(th)) / th2
    # R = I + a K + b K K with K = [p×]
    R[0, 0] = 1.0 - b * (py * py + pz * pz)
    R[1, 1] = 1.0 - b * (px * px + pz * pz)
    R[2, 2] = 1.0 - b * (px * px + py * py)
    R[0, 1] = -a * pz + b * px * py
    R[1, 0] = a * pz + b * px * py
    R[0, 2] = a * py + b * px * pz
    R[2, 0] = -a * py + b * px * pz
    R[1, 2] = -a * px + b * py * pz
    R[2, 1] = a * px + b * py * pz


@njit(**JIT_EXACT)
def _rz_c_r(angle, C, R, out):
    """out = R_z(angle) @ C @ R."""
    tmp = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            tmp[i, j] = C[i, 0] * R[0, j] + C[i, 1] * R[1, j] + C[i, 2] * R[2, j]
    c, s = np.cos(angle), np.sin(angle)
    for j in range(3):
        out[0, j] = c * tmp[0, j] - s * tmp[1, j]
        out[1, j] = s * tmp[0, j] + c * tmp[1, j]
        out[2, j] = tmp[2, j]


@njit(**JIT_EXACT)
def mechanize_kernel(pos0_ecef_m, vel0_ecef_mps, C0_b_e, f_b_mps2, w_b_radps, dt_s):
    """Mechanize N steps; see the numpy twin for the equations. Returns (pos, vel, C_b_e)."""
    n = dt_s.shape[0]
    pos = np.empty((n, 3))
    vel = np.empty((n, 3))
    dcm = np.empty((n, 3, 3))
    r = pos0_ecef_m.copy()
    v = vel0_ecef_mps.copy()
    C = C0_b_e.copy()
    R = np.empty((3, 3))
    c_mid = np.empty((3, 3))
    c_new = np.empty((3, 3))
    g = np.empty(3)
    for k in range(n):
        dt = dt_s[k]
        tx, ty, tz = w_b_radps[k, 0] * dt, w_b_radps[k, 1] * dt, w_b_radps[k, 2] * dt
        _exp(tx, ty, tz, R)
        _rz_c_r(-_OMEGA * dt, C, R, c_new)
        _exp(0.5 * tx, 0.5 * ty, 0.5 * tz, R)
        _rz_c_r(-0.5 * _OMEGA * dt, C, R, c_mid)
        _gravity(r[0] + 0.5 * dt * v[0], r[1] + 0.5 * dt * v[1], r[2] + 0.5 * dt * v[2], g)
        dvx, dvy, dvz = f_b_mps2[k, 0] * dt, f_b_mps2[k, 1] * dt, f_b_mps2[k, 2] * dt
        # Coriolis 2 Ω_ie × v with Ω_ie = (0, 0, ω)
        cor0, cor1 = -2.0 * _OMEGA * v[1], 2.0 * _OMEGA * v[0]
        vn0 = v[0] + c_mid[0, 0] * dvx + c_mid[0, 1] * dvy + c_mid[0, 2] * dvz + (g[0] - cor0) * dt
        vn1 = v[1] + c_mid[1, 0] * dvx + c_mid[1, 1] * dvy + c_mid[1, 2] * dvz + (g[1] - cor1) * dt
        vn2 = v[2] + c_mid[2, 0] * dvx + c_mid[2, 1] * dvy + c_mid[2, 2] * dvz + g[2] * dt
        r[0] += 0.5 * dt * (v[0] + vn0)
        r[1] += 0.5 * dt * (v[1] + vn1)
        r[2] += 0.5 * dt * (v[2] + vn2)
        v[0], v[1], v[2] = vn0, vn1, vn2
        C[:, :] = c_new
        pos[k, :] = r
        vel[k, :] = v
        dcm[k, :, :] = C
    return pos, vel, dcm
