"""Per-satellite geometry of a scenario: which satellites to simulate, and their pseudorange,
carrier range, azimuth/elevation and atmospheric delays at arbitrary receiver times.

Times here are seconds since the scenario start on the receiver clock (``tau_s``), kept
relative so that float64 keeps sub-picosecond resolution; absolute GPS seconds are formed only
to evaluate ephemerides and the trajectory (where 0.2 µs of rounding moves nothing by more
than a millimetre).

Signal model (IS-GPS-200 §20.3.3.3.3.1 for the satellite clock, §20.3.3.4.3.4 for the Earth
rotation during flight): a sample stamped τ on the receiver clock was taken at true time
t = t0 + τ − dt_rx(τ); it carries the signal transmitted at t_tx = t − ρ/c − (I + T)/c,
labelled by the satellite clock t_tx + dt_sv (dt_sv including the relativistic term, minus
TGD: what an L1 single-frequency receiver removes). Hence

    code:    P = ρ + I + T + c·dt_rx − c·dt_sv   (code phase ∝ t0 + τ − P/c)
    carrier: Φ = ρ − I + T + c·dt_rx − c·dt_sv   (ionospheric phase advance)

and the baseband carrier phase is −f_L1·Φ/c. Satellite states come from the ephemeris on a
1 s grid and are interpolated by cubic Hermite polynomials (position with velocity, clock with
drift): the interpolation error is below 1e-6 m for GPS orbits."""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from replaybench.core.constants import C_MPS
from replaybench.core.errors import ConfigError, NotFoundError
from replaybench.core.frames import ecef_to_geodetic, rot_ecef_to_enu
from replaybench.gnss.atmosphere import klobuchar_delay_s, saastamoinen_delay_m
from replaybench.gnss.ephemeris import GpsEphemeris
from replaybench.gnss.navdata import NavData
from replaybench.gnss.orbit import sagnac_rotate, sat_clock, sat_pos_vel
from replaybench.synth.clock import ReceiverClock
from replaybench.synth.trajectory import Trajectory

__all__ = ["NodeGeometry", "SatelliteGeometry", "plan_satellites", "GRID_S"]

GRID_S = 1.0  # spacing of the satellite-state grid [s]
_PLAN_STEP_S = 10.0  # visibility check spacing when choosing satellites [s]
_LIGHT_TIME_ITER = 3  # each iteration gains a factor ~1e-5 (range rate / c)
_DENSE_NODES = 24  # up to this many times the geometry is solved at every time
_COARSE_STEP = 10  # otherwise at every 10th (10 ms for the 1 ms nodes of a block)
_WINDOW_S = 1.0  # times inside one aligned second share one solution (10 blocks)
_WINDOW_PAD_S = 0.02  # the window's nodes extend this far beyond it (filter margins)
_COARSE_DT_S = 0.01  # node spacing of a window


def plan_satellites(nav: NavData, t0_gps_s: float, duration_s: float, trajectory: Trajectory,
                    mask_deg: float, prns: list[int] | None = None,
                    exclude: list[int] | tuple = ()) -> list[GpsEphemeris]:
    """Satellites to simulate: healthy GPS ephemeris valid at the start, above the elevation
    mask at some point of the scenario (checked every 10 s), sorted by PRN. ``prns`` restricts
    the choice (each must have a valid ephemeris)."""
    wanted = sorted({e.prn for e in nav.gps}) if prns is None else sorted(set(prns))
    t = t0_gps_s + np.append(np.arange(0.0, duration_s, _PLAN_STEP_S), duration_s)
    rx, _ = trajectory.position_velocity_ecef(t)
    rx_enu = [rot_ecef_to_enu(*ecef_to_geodetic(r)[:2]) for r in rx]  # one rotation per plan time
    out = []
    for prn in wanted:
        if prn in exclude:
            continue
        try:
            eph = nav.select(prn, t0_gps_s + 0.5 * duration_s)
        except NotFoundError:
            if prns is not None:
                raise ConfigError(f"signals.prns: PRN {prn} has no healthy ephemeris valid at the "
                                  "scenario time in the nav file") from None
            continue
        pos, _ = sat_pos_vel(eph, t - 0.075)
        el = np.array([_elevation(p, r, rot) for p, r, rot in zip(pos, rx, rx_enu, strict=True)])
        if prns is not None or np.any(el >= np.radians(mask_deg)):
            out.append(eph)
    return out


def _elevation(sat: np.ndarray, rx: np.ndarray, rx_ecef_to_enu: np.ndarray) -> float:
    enu = rx_ecef_to_enu @ (sat - rx)
    return float(np.arcsin(enu[2] / np.linalg.norm(enu)))


@dataclass(slots=True)
class NodeGeometry:
    """Geometry of K satellites at M receiver-clock times ``tau_s`` (since the start)."""

    tau_s: np.ndarray  # (M,)
    range_m: np.ndarray  # (K, M) geometric range (Sagnac included)
    sat_clock_s: np.ndarray  # (K, M) dt_sv (relativistic term, −TGD)
    rx_clock_s: np.ndarray  # (M,) dt_rx
    iono_m: np.ndarray  # (K, M) L1 group delay (0 when off)
    tropo_m: np.ndarray  # (K, M) (0 when off)
    az_rad: np.ndarray  # (K, M)
    el_rad: np.ndarray  # (K, M)
    rx_ecef_m: np.ndarray  # (M, 3)
    rx_vel_mps: np.ndarray  # (M, 3)
    rx_lla: tuple[float, float, float]  # geodetic position at the first node (deg, deg, m)

    @property
    def code_range_m(self) -> np.ndarray:
        """P of the module docstring, (K, M)."""
        return self.range_m + self.iono_m + self.tropo_m + self._clock_m()

    @property
    def carrier_range_m(self) -> np.ndarray:
        """Φ of the module docstring, (K, M)."""
        return self.range_m - self.iono_m + self.tropo_m + self._clock_m()

    def _clock_m(self) -> np.ndarray:
        return C_MPS * (self.rx_clock_s[None, :] - self.sat_clock_s)


class SatelliteGeometry:
    """Evaluate :class:`NodeGeometry` for a fixed set of satellites along a trajectory."""

    def __init__(self, ephs: list[GpsEphemeris], t0_gps_s: float, duration_s: float, trajectory: Trajectory,
                 clock: ReceiverClock, iono: tuple | None, tropo: bool) -> None:
        self.ephs = list(ephs)
        self.prns = np.array([e.prn for e in ephs], dtype=np.int64)
        self.t0_gps_s = float(t0_gps_s)
        self.trajectory = trajectory
        self.clock = clock
        self.iono = iono
        self.tropo = tropo
        self._grid0 = -2.0  # grid time of node 0, relative to the start [s]
        self._windows: dict[int, tuple] = {}
        self._lock = threading.Lock()
        n = int(np.ceil((duration_s + 4.0) / GRID_S)) + 1
        grid = self.t0_gps_s + self._grid0 + np.arange(n) * GRID_S
        k = len(ephs)
        self._pos = np.empty((k, n, 3))
        self._vel = np.empty((k, n, 3))
        self._clk = np.empty((k, n))
        self._drift = np.empty((k, n))
        for i, eph in enumerate(ephs):
            self._pos[i], self._vel[i] = sat_pos_vel(eph, grid)
            self._clk[i], self._drift[i] = sat_clock(eph, grid)

    def _hermite(self, t_rel: np.ndarray):
        """Satellite position (K, M, 3) and clock (K, M) at times t_rel (K, M) since the start."""
        x = (t_rel - self._grid0) / GRID_S
        i0 = np.clip(np.floor(x).astype(np.int64), 0, self._clk.shape[1] - 2)
        u = x - i0
        h00 = (1 + 2 * u) * (1 - u) ** 2
        h10 = u * (1 - u) ** 2
        h01 = u * u * (3 - 2 * u)
        h11 = u * u * (u - 1)
        ks = np.arange(t_rel.shape[0])[:, None]
        p0, p1 = self._pos[ks, i0], self._pos[ks, i0 + 1]
        v0, v1 = self._vel[ks, i0] * GRID_S, self._vel[ks, i0 + 1] * GRID_S
        pos = h00[..., None] * p0 + h10[..., None] * v0 + h01[..., None] * p1 + h11[..., None] * v1
        c0, c1 = self._clk[ks, i0], self._clk[ks, i0 + 1]
        d0, d1 = self._drift[ks, i0] * GRID_S, self._drift[ks, i0 + 1] * GRID_S
        clk = h00 * c0 + h10 * d0 + h01 * c1 + h11 * d1
        return pos, clk

    def evaluate(self, tau_s: np.ndarray) -> NodeGeometry:
        """Geometry at receiver-clock times ``tau_s`` (M,) since the start (increasing).

        For more than ``_DENSE_NODES`` times the geometry is solved on a 10 ms grid and
        interpolated by cubic splines (range, satellite clock, atmosphere, angles, receiver
        state: all smooth, errors < 1e-4 m): the grid of the aligned second that contains the
        times (so the 10 blocks of a second share one solution), or every ``_COARSE_STEP``-th
        time otherwise. The receiver clock, piecewise linear, is evaluated at every time."""
        tau = np.asarray(tau_s, dtype=float)
        if tau.size <= _DENSE_NODES:
            return self._evaluate_exact(tau)
        win = np.floor(tau[tau.size // 2] / _WINDOW_S)
        if tau[0] >= win * _WINDOW_S - _WINDOW_PAD_S and tau[-1] <= (win + 1) * _WINDOW_S + _WINDOW_PAD_S:
            spline, lla, k = self._window_spline(int(win))  # blocks: one solution per second
        else:
            idx = np.unique(np.concatenate(([0], np.arange(1, tau.size - 1, _COARSE_STEP),
                                            [tau.size - 2, tau.size - 1])))
            idx = idx[np.concatenate(([True], np.diff(tau[idx]) > 0))]  # filter margins may be empty
            spline, lla, k = self._spline(tau[idx])
        y = spline(tau)
        rng, clk, iono, tropo, az, el = (y[i * k:(i + 1) * k] for i in range(6))
        rx, vel = y[6 * k:6 * k + 3].T, y[6 * k + 3:6 * k + 6].T
        return NodeGeometry(tau, rng, clk, self.clock.offset_s(tau), iono, tropo, np.mod(az, 2 * np.pi), el,
                            np.ascontiguousarray(rx), np.ascontiguousarray(vel), lla)

    def _spline(self, x: np.ndarray):
        """Cubic splines through the exact geometry at times x: (spline, rx_lla, K)."""
        c = self._evaluate_exact(x)
        stack = np.concatenate([c.range_m, c.sat_clock_s, c.iono_m, c.tropo_m, np.unwrap(c.az_rad, axis=1),
                                c.el_rad, c.rx_ecef_m.T, c.rx_vel_mps.T])
        return CubicSpline(x, stack, axis=1), c.rx_lla, c.range_m.shape[0]

    def _window_spline(self, win: int):
        """Splines of the 1 s window ``win`` (nodes every 10 ms, ±20 ms beyond its ends); a small
        cache keyed by the window, so the result never depends on the order of the calls."""
        with self._lock:
            hit = self._windows.get(win)
        if hit is not None:
            return hit
        x = win * _WINDOW_S + np.arange(-2, int(round(_WINDOW_S / _COARSE_DT_S)) + 3) * _COARSE_DT_S
        val = self._spline(x)
        with self._lock:
            self._windows[win] = val
            while len(self._windows) > 4:
                self._windows.pop(min(self._windows))
        return val

    def _evaluate_exact(self, tau: np.ndarray) -> NodeGeometry:
        dt_rx = self.clock.offset_s(tau)
        t_true = tau - dt_rx  # relative true GPS time of reception
        rx, vel = self.trajectory.position_velocity_ecef(self.t0_gps_s + t_true)
        lat, lon, h = ecef_to_geodetic(rx[0])
        flight = self._flight_guess(t_true, rx)
        pos, clk = self._hermite(t_true[None, :] - flight)  # one full light-time step
        rot = sagnac_rotate(pos, flight)
        los = rot - rx[None, :, :]
        rng = np.linalg.norm(los, axis=-1)
        enu = los @ rot_ecef_to_enu(lat, lon).T
        az = np.mod(np.arctan2(enu[..., 0], enu[..., 1]), 2 * np.pi)
        el = np.arcsin(np.clip(enu[..., 2] / rng, -1.0, 1.0))
        sub = np.unique([0, tau.size // 2, tau.size - 1])  # atmosphere: 3 nodes, parabola between
        zeros = np.zeros_like(rng)
        iono = zeros
        if self.iono is not None:
            alpha, beta = self.iono
            i3 = C_MPS * klobuchar_delay_s(alpha, beta, np.radians(lat), np.radians(lon), az[:, sub],
                                           el[:, sub], self.t0_gps_s + t_true[None, sub])
            iono = np.where(el > 0, _parabola(tau[sub], i3, tau), 0.0)
        tropo = zeros
        if self.tropo:
            tropo = _parabola(tau[sub], saastamoinen_delay_m(np.radians(lat), h, el[:, sub]), tau)
        lla = (float(lat), float(lon), float(h))
        return NodeGeometry(tau, rng, clk, dt_rx, iono, tropo, az, el, rx, vel, lla)

    def _flight_guess(self, t_true: np.ndarray, rx: np.ndarray) -> np.ndarray:
        """Signal flight time (K, M): the light-time iteration converged at three nodes (first,
        middle, last), then interpolated by a parabola (the flight time is smooth to 1e-12 s
        over 0.1 s); the caller's single full step then brings it to ~1e-17 s."""
        idx = np.unique([0, t_true.size // 2, t_true.size - 1])
        t3, rx3 = t_true[idx], rx[idx]
        flight = np.full((len(self.ephs), idx.size), 0.075)
        for _ in range(_LIGHT_TIME_ITER):
            pos, _ = self._hermite(t3[None, :] - flight)
            rng = np.linalg.norm(sagnac_rotate(pos, flight) - rx3[None], axis=-1)
            flight = rng / C_MPS
        return _parabola(t3 - t3[0], flight, t_true - t3[0])


def _parabola(x3: np.ndarray, y3: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Values (K, M) at x of the parabolas through (x3, y3[k]) (3 points; fewer: constant/line)."""
    if x3.size == 1:
        return np.repeat(y3, x.size, axis=1)
    if x3.size == 2:
        return y3[:, :1] + (y3[:, 1:] - y3[:, :1]) * ((x - x3[0]) / (x3[1] - x3[0]))[None, :]
    (x0, x1, x2), u = x3, x[None, :]
    l0 = (u - x1) * (u - x2) / ((x0 - x1) * (x0 - x2))
    l1 = (u - x0) * (u - x2) / ((x1 - x0) * (x1 - x2))
    l2 = (u - x0) * (u - x1) / ((x2 - x0) * (x2 - x1))
    return y3[:, :1] * l0 + y3[:, 1:2] * l1 + y3[:, 2:3] * l2
