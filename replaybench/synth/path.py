"""Waypoint path geometry and speed profiles for the moving trajectories.

Paths live in the local ENU tangent plane of an origin: straight legs joined by
clothoid–arc–clothoid turns (continuous curvature), with an optional height profile. The speed
profile along a path obeys maximum speed, acceleration/deceleration and lateral-acceleration
limits with stops (see ``synth.trajectory`` for how it is smoothed)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.ndimage import maximum_filter1d

from replaybench.core.errors import ConfigError

__all__ = ["DS_M", "DT_PROFILE_S", "PathGeometry", "MotionLimits", "build_path", "speed_limited_profile",
           "box_smooth"]

DS_M = 0.1  # arc-length grid of paths and speed profiles [m]
DT_PROFILE_S = 0.01  # time grid of the smoothed speed profile [s]


# ----------------------------------------------------------------------------- path geometry
def _integrate_heading(s, kappa, psi0):
    """Heading ψ(s) (exact for κ linear between nodes) and Simpson-integrated E/N coordinates."""
    h = np.diff(s)
    psi = psi0 + np.concatenate([[0.0], np.cumsum(0.5 * h * (kappa[1:] + kappa[:-1]))])
    psi_mid = 0.5 * (psi[1:] + psi[:-1]) + (kappa[:-1] - kappa[1:]) * h / 8.0
    de = h / 6.0 * (np.cos(psi[:-1]) + 4.0 * np.cos(psi_mid) + np.cos(psi[1:]))
    dn = h / 6.0 * (np.sin(psi[:-1]) + 4.0 * np.sin(psi_mid) + np.sin(psi[1:]))
    return psi, np.concatenate([[0.0], np.cumsum(de)]), np.concatenate([[0.0], np.cumsum(dn)])


def _turn_shape(dpsi: float, radius_m: float, clothoid_m: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Curvature breakpoints (s, κ) of a symmetric clothoid–arc–clothoid turn by ``dpsi`` and its
    setback (distance from the corner to each tangent point) [m]."""
    lc = min(clothoid_m, radius_m * abs(dpsi))
    la = radius_m * abs(dpsi) - lc
    km = np.sign(dpsi) / radius_m
    bs = np.array([0.0, lc, lc + la, 2 * lc + la])
    bk = np.array([0.0, km, km, 0.0])
    s = np.union1d(np.linspace(0.0, bs[-1], 2001), bs)
    _, x, y = _integrate_heading(s, np.interp(s, bs, bk), 0.0)
    return bs, bk, float(x[-1] - y[-1] / np.tan(dpsi))


@dataclass(frozen=True, slots=True)
class PathGeometry:
    """Planar path on an arc-length grid s [m]: E, N [m], direction angle ψ = atan2(dN, dE) [rad]
    (counterclockwise from east), curvature κ = dψ/ds [1/m] (left turns positive), stop positions."""

    s_m: np.ndarray
    e_m: np.ndarray
    n_m: np.ndarray
    psi_rad: np.ndarray
    kappa_pm: np.ndarray
    stops_s_m: np.ndarray
    height: PchipInterpolator | None = None  # height above the tangent plane [m] versus s

    def slope(self, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Height u(s) [m], du/ds [-] and d²u/ds² [1/m] (zeros on a flat path)."""
        s = np.clip(s, 0.0, self.length_m)
        if self.height is None:
            z = np.zeros_like(s)
            return z, z.copy(), z.copy()
        return self.height(s), self.height(s, 1), self.height(s, 2)

    @property
    def length_m(self) -> float:
        return float(self.s_m[-1])

    def eval(self, s):
        """E, N, ψ, κ at arc lengths s: cubic Hermite for E/N (tangent = (cos ψ, sin ψ)), exact ψ, κ."""
        s = np.clip(s, 0.0, self.length_m)
        i = np.clip(np.searchsorted(self.s_m, s, side="right") - 1, 0, len(self.s_m) - 2)
        h = self.s_m[i + 1] - self.s_m[i]
        u = (s - self.s_m[i]) / h
        k0, k1 = self.kappa_pm[i], self.kappa_pm[i + 1]
        ds = s - self.s_m[i]
        psi = self.psi_rad[i] + k0 * ds + (k1 - k0) / (2 * h) * ds * ds
        h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
        p0, p1 = self.psi_rad[i], self.psi_rad[i + 1]
        e = h00 * self.e_m[i] + h10 * h * np.cos(p0) + h01 * self.e_m[i + 1] + h11 * h * np.cos(p1)
        n = h00 * self.n_m[i] + h10 * h * np.sin(p0) + h01 * self.n_m[i + 1] + h11 * h * np.sin(p1)
        return e, n, psi, k0 + (k1 - k0) * u


def build_path(wp_enu: np.ndarray, radius_m: float, clothoid_m: float,
                stop_indices: list[int], heights_m: np.ndarray | None = None) -> PathGeometry:
    """Straight legs between ENU waypoints (K, 2) joined by turns; stops at the start of the turn
    at each listed waypoint (or at the waypoint itself when the path runs straight through).
    ``heights_m`` (K,) gives a height profile, monotone-cubic (PCHIP) in arc length through the
    waypoints (at mid-turn for corners)."""
    d = np.diff(wp_enu, axis=0)
    leg = np.linalg.norm(d, axis=1)
    if np.any(leg <= 0.0):
        raise ConfigError("trajectory waypoints: two consecutive waypoints coincide")
    u = d / leg[:, None]
    setback, turns = np.zeros(len(wp_enu)), {}
    for i in range(1, len(wp_enu) - 1):
        dpsi = float(np.arctan2(u[i - 1, 0] * u[i, 1] - u[i - 1, 1] * u[i, 0], u[i - 1] @ u[i]))
        if abs(dpsi) < 1e-9:
            continue
        if abs(dpsi) > np.radians(170.0):
            raise ConfigError(f"trajectory waypoint {i}: turn of {np.degrees(dpsi):.1f} deg; "
                              "at most 170 allowed")
        turns[i] = _turn_shape(dpsi, radius_m, clothoid_m)
        setback[i] = turns[i][2]
    bs, bk, stops, s0, s_wp = [0.0], [0.0], [], 0.0, [0.0]
    for i in range(len(leg)):
        straight = leg[i] - setback[i] - setback[i + 1]
        if straight < 0.0:
            raise ConfigError(f"trajectory waypoints {i} and {i + 1} are {leg[i]:.1f} m apart, too close for "
                              f"turn_radius_m={radius_m}; use a smaller radius or move the waypoints")
        s0 += straight
        bs.append(s0)
        bk.append(0.0)
        if i + 1 in stop_indices:
            stops.append(s0)
        s_wp.append(s0)
        if i + 1 in turns:
            tb, tk, _ = turns[i + 1]
            bs.extend(s0 + tb[1:])
            bk.extend(tk[1:])
            s_wp[-1] += 0.5 * tb[-1]
            s0 += tb[-1]
    bs, bk = np.asarray(bs), np.asarray(bk)
    height = None
    if heights_m is not None and np.ptp(heights_m) > 0.0:
        height = PchipInterpolator(np.asarray(s_wp), np.asarray(heights_m, dtype=float))
        grade = np.abs(height(np.linspace(0.0, s0, int(s0 / DS_M) + 2), 1)).max()
        if grade > 0.3:
            raise ConfigError(f"trajectory waypoint heights give a {100 * grade:.0f} % grade; "
                              "at most 30 % allowed")
    s = np.union1d(np.linspace(0.0, s0, int(np.ceil(s0 / DS_M)) + 1), bs)
    kappa = np.interp(s, bs, bk)
    psi, e, n = _integrate_heading(s, kappa, float(np.arctan2(u[0, 1], u[0, 0])))
    return PathGeometry(s, e + wp_enu[0, 0], n + wp_enu[0, 1], psi, kappa, np.asarray(stops), height)


# ----------------------------------------------------------------------------- speed profile
def box_smooth(x: np.ndarray, n: int) -> np.ndarray:
    """Centred moving average of odd length n with edge padding."""
    if n <= 1:
        return x.copy()
    pad = n // 2
    c = np.cumsum(np.concatenate([np.full(pad + 1, x[0]), x, np.full(pad, x[-1])]))
    return (c[n:] - c[:-n]) / n


def speed_limited_profile(geom: PathGeometry, cfg: MotionLimits):
    """Forward/backward pass with acceleration limits on the arc-length grid → (t, s) nodes with
    the dwells inserted, and the time each stop begins."""
    s = np.union1d(geom.s_m, geom.stops_s_m)
    _, _, _, kappa = geom.eval(s)
    # the later time smoothing mixes speeds within ±smoothing_s, i.e. ±max_speed·smoothing_s of path:
    # limit the speed by the largest curvature in that neighbourhood (1.5 × margin for the grid)
    half = int(np.ceil(1.5 * cfg.max_speed_mps * cfg.smoothing_s / DS_M))
    kappa_env = maximum_filter1d(np.abs(kappa), size=2 * half + 1, mode="nearest")
    vlim = np.minimum(cfg.max_speed_mps, np.sqrt(cfg.max_lateral_accel_mps2 / np.maximum(kappa_env, 1e-12)))
    vlim /= np.sqrt(1.0 + geom.slope(s)[1] ** 2)  # the limits are on the 3-D speed; s is horizontal
    stop_idx = np.searchsorted(s, geom.stops_s_m)
    vlim[[0, -1]] = 0.0
    vlim[stop_idx] = 0.0
    ds = np.diff(s)
    v = vlim.copy()
    for i in range(1, len(s)):
        v[i] = min(v[i], np.sqrt(v[i - 1] ** 2 + 2 * cfg.accel_mps2 * ds[i - 1]))
    for i in range(len(s) - 2, -1, -1):
        v[i] = min(v[i], np.sqrt(v[i + 1] ** 2 + 2 * cfg.decel_mps2 * ds[i]))
    t = np.concatenate([[0.0], np.cumsum(2 * ds / (v[1:] + v[:-1]))])
    dwell = np.zeros(len(s))
    dwell[stop_idx] = cfg.stop_dwell_s
    t_arr = np.repeat(t + np.concatenate([[0.0], np.cumsum(dwell)[:-1]]), 2)
    t_arr[1::2] += dwell
    return t_arr, np.repeat(s, 2), t_arr[0::2][stop_idx]


@dataclass(frozen=True, slots=True)
class MotionLimits:
    max_speed_mps: float
    accel_mps2: float
    decel_mps2: float
    max_lateral_accel_mps2: float
    stop_dwell_s: float
    initial_dwell_s: float
    smoothing_s: float
