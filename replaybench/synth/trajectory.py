"""Receiver trajectories: static, waypoints with a speed profile, tabulated; kart and urban presets.

Every trajectory answers, at arbitrary GPS times ``t_gps_s`` (array, seconds since the GPS
epoch), the ECEF position/velocity/acceleration of the antenna (= IMU, no lever arm) and the
body attitude. The body frame is car-like: x forward along the path tangent, y right, z down,
roll 0 with respect to the local level; yaw is the heading of travel and pitch the slope of the
tangent. Before ``start_gps_s`` and after the end of the motion the vehicle is at rest.

Waypoint paths live in the local ENU tangent plane of an origin: straight legs joined by
clothoid–arc–clothoid turns, so curvature is continuous (C2 path); the speed profile obeys
maximum speed, acceleration/deceleration and lateral-acceleration limits with stops, and is
smoothed twice by a moving average of ``smoothing_s`` (continuous acceleration, bounded
jerk). A moving average never raises the maximum of speed or acceleration, so the limits
hold after smoothing; stop positions are kept because the speed is zero around them.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.interpolate import CubicSpline, make_smoothing_spline

from replaybench.core.errors import ConfigError, InputFormatError
from replaybench.core.frames import ecef_to_geodetic, geodetic_to_ecef, rot_ecef_to_enu
from replaybench.core.rotations import (
    OMEGA_IE_E_RADPS,
    dcm_to_euler,
    ned_to_ecef_dcm,
    so3_log,
)
from replaybench.core.sensors import REFERENCE_DTYPE
from replaybench.synth.path import (
    DT_PROFILE_S,
    MotionLimits,
    PathGeometry,
    box_smooth,
    build_path,
    speed_limited_profile,
)

__all__ = [
    "TrajectoryState", "Trajectory", "StaticTrajectory", "PathTrajectory", "TabulatedTrajectory",
    "StopConfig", "StaticConfig", "WaypointsConfig", "KartLoopConfig", "UrbanGridConfig",
    "TrajectoryConfig", "reference_rows",
]

_RATE_STEP_S = 1e-3  # central-difference step for body angular rate [s]


@dataclass(frozen=True, slots=True)
class TrajectoryState:
    """Kinematic state at N epochs: positions etc. (N, 3) in ECEF, C_b_e (N, 3, 3) body→ECEF,
    rpy_rad (N, 3) body→NED roll/pitch/yaw."""

    t_gps_s: np.ndarray
    pos_ecef_m: np.ndarray
    vel_ecef_mps: np.ndarray
    acc_ecef_mps2: np.ndarray
    C_b_e: np.ndarray
    rpy_rad: np.ndarray


class Trajectory(ABC):
    """A receiver trajectory sampled at arbitrary GPS times; subclasses give ``_kinematics``."""

    start_gps_s: float
    end_gps_s: float  # end of the motion; the vehicle rests at its final state afterwards
    roll_gain_rad_per_mps2: float = 0.0  # body roll outward per m/s² of lateral acceleration

    @abstractmethod
    def _kinematics(self, t_rel_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, acceleration, forward unit vector), each (N, 3) in ECEF, at times
        relative to ``start_gps_s`` (small numbers keep sub-microsecond resolution)."""

    def _rel(self, t_gps_s, offset_s: float = 0.0) -> np.ndarray:
        return (np.atleast_1d(np.asarray(t_gps_s, dtype=float)) - self.start_gps_s) + offset_s

    def position_velocity_ecef(self, t_gps_s) -> tuple[np.ndarray, np.ndarray]:
        """ECEF position [m] and velocity [m/s], (N, 3), at GPS times (N,): what the IQ generator samples."""
        pos, vel, _, _ = self._kinematics(self._rel(t_gps_s))
        return pos, vel

    def attitude(self, t_gps_s, offset_s: float = 0.0) -> np.ndarray:
        """Body→ECEF DCM C_b_e, (N, 3, 3), at GPS times (+ ``offset_s``)."""
        pos, _, acc, fwd = self._kinematics(self._rel(t_gps_s, offset_s))
        return _body_dcm(pos, fwd, acc, self.roll_gain_rad_per_mps2)

    def state(self, t_gps_s) -> TrajectoryState:
        t = np.atleast_1d(np.asarray(t_gps_s, dtype=float))
        pos, vel, acc, fwd = self._kinematics(self._rel(t))
        lat, lon = _lat_lon_rad(pos)
        c_b_e = _body_dcm(pos, fwd, acc, self.roll_gain_rad_per_mps2, lat_lon_rad=(lat, lon))
        c_b_n = np.swapaxes(ned_to_ecef_dcm(lat, lon), -1, -2) @ c_b_e
        return TrajectoryState(t, pos, vel, acc, c_b_e, dcm_to_euler(c_b_n))

    def angular_rate_body(self, t_gps_s) -> np.ndarray:
        """ω_ib_b [rad/s], (N, 3): body rate w.r.t. inertial space (what a gyro senses), from a
        central difference of the attitude plus Earth rate resolved in the body frame."""
        t = np.atleast_1d(np.asarray(t_gps_s, dtype=float))
        c0, cm, cp = self.attitude(t), self.attitude(t, -_RATE_STEP_S), self.attitude(t, _RATE_STEP_S)
        w_eb = so3_log(np.swapaxes(cm, -1, -2) @ cp) / (2 * _RATE_STEP_S)
        return w_eb + np.swapaxes(c0, -1, -2) @ OMEGA_IE_E_RADPS


def _lat_lon_rad(pos_ecef_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lla = ecef_to_geodetic(pos_ecef_m)
    return np.radians(lla[..., 0]), np.radians(lla[..., 1])


def _body_dcm(pos: np.ndarray, fwd: np.ndarray, acc: np.ndarray, roll_gain: float,
              lat_lon_rad: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Car-like body axes: x = forward, y = right and level, z = x × y (down-ish); with a roll
    gain the body then rolls about x by φ = −gain · (a · y), outward in a turn. ``lat_lon_rad``
    is the geodetic position of ``pos`` when the caller has it already."""
    lat, lon = lat_lon_rad if lat_lon_rad is not None else _lat_lon_rad(pos)
    down = ned_to_ecef_dcm(lat, lon)[..., :, 2]
    x = fwd / np.linalg.norm(fwd, axis=-1, keepdims=True)
    y = np.cross(down, x)
    y /= np.linalg.norm(y, axis=-1, keepdims=True)
    z = np.cross(x, y)
    if roll_gain:
        phi = -roll_gain * np.sum(acc * y, axis=-1, keepdims=True)
        y, z = np.cos(phi) * y + np.sin(phi) * z, np.cos(phi) * z - np.sin(phi) * y
    return np.stack([x, y, z], axis=-1)


# ----------------------------------------------------------------------------- static
class StaticTrajectory(Trajectory):
    """At rest at a geodetic position, level, with the given heading."""

    def __init__(self, lat_deg: float, lon_deg: float, h_m: float, heading_deg: float = 0.0,
                 start_gps_s: float = 0.0):
        self.start_gps_s = self.end_gps_s = float(start_gps_s)
        self._pos = geodetic_to_ecef(lat_deg, lon_deg, h_m)
        yaw = np.radians(heading_deg)
        c_n_e = ned_to_ecef_dcm(np.radians(lat_deg), np.radians(lon_deg))
        self._fwd = c_n_e @ np.array([np.cos(yaw), np.sin(yaw), 0.0])

    def _kinematics(self, t_rel_s):
        n = len(t_rel_s)
        z = np.zeros((n, 3))
        return np.tile(self._pos, (n, 1)), z, z.copy(), np.tile(self._fwd, (n, 1))


class PathTrajectory(Trajectory):
    """A vehicle driving an ENU path (flat or with a height profile) with a smoothed speed
    profile that respects the limits. ``arc_length(t)`` is the horizontal distance travelled."""

    def __init__(self, origin_lla: tuple[float, float, float], geom: PathGeometry, limits: MotionLimits,
                 start_gps_s: float = 0.0):
        self.start_gps_s = float(start_gps_s)
        self.geometry = geom
        self._origin = geodetic_to_ecef(*origin_lla)
        self._R_enu_e = rot_ecef_to_enu(origin_lla[0], origin_lla[1]).T
        if limits.stop_dwell_s and limits.stop_dwell_s <= 2 * limits.smoothing_s:
            raise ConfigError(f"trajectory stop dwell {limits.stop_dwell_s} s must exceed twice "
                              f"smoothing_s={limits.smoothing_s} s")
        t_nodes, s_nodes, t_stops = speed_limited_profile(geom, limits)
        n_box = 2 * int(round(0.5 * limits.smoothing_s / DT_PROFILE_S)) + 1
        w_s = n_box * DT_PROFILE_S  # two moving averages of width w spread motion by w each way
        lead = limits.initial_dwell_s + w_s
        t_u = np.arange(0.0, lead + t_nodes[-1] + 2 * w_s + 1.0, DT_PROFILE_S)
        s_u = box_smooth(box_smooth(np.interp(t_u - lead, t_nodes, s_nodes, left=0.0), n_box), n_box)
        self._spline = CubicSpline(t_u, s_u)
        self._t_end = float(t_u[-1])
        self.end_gps_s = self.start_gps_s + self._t_end
        #: (K, 2) GPS intervals during which the vehicle is guaranteed at rest at a traffic stop
        rest = np.stack([t_stops + w_s, t_stops + limits.stop_dwell_s - w_s], axis=-1)
        self.stop_intervals_gps_s = rest + lead + self.start_gps_s

    def arc_length(self, t_gps_s) -> np.ndarray:
        """Horizontal distance travelled along the path [m] at GPS times."""
        return self._spline(np.clip(np.asarray(t_gps_s, float) - self.start_gps_s, 0.0, self._t_end))

    def _kinematics(self, t_rel_s):
        tr = np.clip(t_rel_s, 0.0, self._t_end)
        moving = (t_rel_s > 0.0) & (t_rel_s < self._t_end)
        s = self._spline(tr)
        sd = np.where(moving, self._spline(tr, 1), 0.0)
        sdd = np.where(moving, self._spline(tr, 2), 0.0)
        e, n, psi, kap = self.geometry.eval(s)
        u, du, ddu = self.geometry.slope(s)
        c, sn = np.cos(psi), np.sin(psi)
        pos = np.stack([e, n, u], -1)
        fwd = np.stack([c, sn, du], -1)  # d(position)/ds, s = horizontal arc length
        vel = sd[:, None] * fwd
        acc = sdd[:, None] * fwd + (sd * sd)[:, None] * np.stack([-kap * sn, kap * c, ddu], -1)
        R = self._R_enu_e
        return self._origin + pos @ R.T, vel @ R.T, acc @ R.T, fwd @ R.T


# ----------------------------------------------------------------------------- tabulated
class TabulatedTrajectory(Trajectory):
    """Trajectory from arrays of GPS times (N,) and ECEF positions (N, 3), e.g. an imported
    CSV/NMEA track, through a cubic smoothing spline per axis (``smoothing_lam`` as in
    scipy's make_smoothing_spline; None = generalized cross-validation). Heading follows the
    velocity; below ``min_speed_mps`` the last heading is held."""

    def __init__(self, t_gps_s, pos_ecef_m, smoothing_lam: float | None = None,
                 min_speed_mps: float = 0.3, heading_deg: float = 0.0):
        t = np.asarray(t_gps_s, dtype=float)
        p = np.asarray(pos_ecef_m, dtype=float)
        if t.ndim != 1 or p.shape != (t.size, 3) or t.size < 5:
            raise InputFormatError(f"tabulated trajectory needs t (N,) and ECEF (N, 3) with N >= 5, got "
                                   f"{t.shape} and {p.shape}")
        if not np.all(np.diff(t) > 0):
            raise InputFormatError("tabulated trajectory times must strictly increase")
        self.start_gps_s, self.end_gps_s = float(t[0]), float(t[-1])
        self._p0 = p[0].copy()
        tr = t - t[0]
        self._t_end = float(tr[-1])
        self._splines = [make_smoothing_spline(tr, p[:, k] - p[0, k], lam=smoothing_lam) for k in range(3)]
        vel = np.stack([sp.derivative(1)(tr) for sp in self._splines], -1)
        fwd = self._held_forward(tr, p, vel, min_speed_mps, heading_deg)
        self._fwd = CubicSpline(tr, fwd)

    @staticmethod
    def _held_forward(t, p, vel, min_speed_mps, heading_deg):
        speed = np.linalg.norm(vel, axis=1)
        ok = speed >= min_speed_mps
        lat, lon, _ = ecef_to_geodetic(p[0])
        yaw = np.radians(heading_deg)
        first = ned_to_ecef_dcm(np.radians(lat), np.radians(lon)) @ np.array([np.cos(yaw), np.sin(yaw), 0.0])
        fwd = np.empty_like(vel)
        last = vel[np.argmax(ok)] / speed[np.argmax(ok)] if ok.any() else first
        for k in range(len(t)):
            if ok[k]:
                last = vel[k] / speed[k]
            fwd[k] = last
        return fwd

    def _kinematics(self, t_rel_s):
        tc = np.clip(t_rel_s, 0.0, self._t_end)
        inside = ((t_rel_s > 0.0) & (t_rel_s < self._t_end))[:, None]
        pos = self._p0 + np.stack([sp(tc) for sp in self._splines], -1)
        vel = np.where(inside, np.stack([sp.derivative(1)(tc) for sp in self._splines], -1), 0.0)
        acc = np.where(inside, np.stack([sp.derivative(2)(tc) for sp in self._splines], -1), 0.0)
        return pos, vel, acc, self._fwd(tc)


# ----------------------------------------------------------------------------- configuration
class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class StopConfig(_Frozen):
    """A traffic stop at a waypoint (index into ``waypoints``), before its turn."""

    waypoint: int = Field(ge=0)
    dwell_s: float = Field(gt=0.0)


class _MotionConfig(_Frozen):
    max_speed_mps: float = Field(10.0, gt=0.0)
    accel_mps2: float = Field(1.0, gt=0.0)
    decel_mps2: float = Field(1.5, gt=0.0)
    max_lateral_accel_mps2: float = Field(2.0, gt=0.0)
    turn_radius_m: float = Field(8.0, gt=0.0)
    clothoid_length_m: float = Field(4.0, gt=0.0)
    initial_dwell_s: float = Field(10.0, ge=0.0)  # at rest at the start (alignment)
    smoothing_s: float = Field(1.0, ge=0.0)  # moving-average width of the speed profile
    roll_per_lateral_accel_deg: float = Field(0.0, ge=0.0, le=5.0)  # body roll [deg per m/s²]

    def _finish(self, traj: PathTrajectory) -> PathTrajectory:
        traj.roll_gain_rad_per_mps2 = float(np.radians(self.roll_per_lateral_accel_deg))
        return traj

    def _limits(self, dwell_s: float) -> MotionLimits:
        return MotionLimits(self.max_speed_mps, self.accel_mps2, self.decel_mps2,
                             self.max_lateral_accel_mps2, dwell_s, self.initial_dwell_s, self.smoothing_s)


class StaticConfig(_Frozen):
    """``{type: static, position: [lat_deg, lon_deg, h_m], heading_deg: 0}``."""

    type: Literal["static"] = "static"
    position: tuple[float, float, float]
    heading_deg: float = 0.0

    def build(self, start_gps_s: float, duration_s: float) -> StaticTrajectory:
        _check_position(self.position)
        lat, lon, h = self.position
        return StaticTrajectory(lat, lon, h, self.heading_deg, start_gps_s)


class WaypointsConfig(_MotionConfig):
    """Waypoints as [lat_deg, lon_deg] (``frame: geodetic``, at ``height_m``) or [east_m, north_m]
    relative to ``origin`` (``frame: enu``); ``closed`` loops ``laps`` times."""

    type: Literal["waypoints"] = "waypoints"
    waypoints: list[tuple[float, float] | tuple[float, float, float]] = Field(min_length=2)
    frame: Literal["geodetic", "enu"] = "geodetic"
    origin: tuple[float, float, float] | None = None
    height_m: float = 0.0
    closed: bool = False
    laps: int = Field(1, ge=1)
    stops: list[StopConfig] = Field(default_factory=list)

    def build(self, start_gps_s: float, duration_s: float) -> PathTrajectory:
        if len({len(w) for w in self.waypoints}) != 1:
            raise ConfigError("trajectory.waypoints: give every waypoint 2 values, or every waypoint 3 "
                              "(with height)")
        wp = np.asarray(self.waypoints, dtype=float)
        heights = wp[:, 2] if wp.shape[1] == 3 else None
        if self.frame == "enu":
            if self.origin is None:
                raise ConfigError("trajectory.origin [lat_deg, lon_deg, h_m] is required with frame: enu")
            origin = self.origin
        else:
            h = wp[:, 2] if heights is not None else np.full(len(wp), self.height_m)
            origin = (wp[0, 0], wp[0, 1], float(h[0]))
            enu = (geodetic_to_ecef(wp[:, 0], wp[:, 1], h) - geodetic_to_ecef(*origin)) @ \
                rot_ecef_to_enu(origin[0], origin[1]).T
            wp, heights = enu[:, :2], (enu[:, 2] if heights is not None else None)
        wp = wp[:, :2]
        _check_position(origin)
        for st in self.stops:
            if st.waypoint >= len(wp):
                raise ConfigError(f"trajectory.stops: waypoint {st.waypoint} does not exist "
                                  f"({len(wp)} waypoints)")
        dwell = {st.waypoint: st.dwell_s for st in self.stops}
        if len(set(dwell.values())) > 1:
            raise ConfigError("trajectory.stops: all stops must have the same dwell_s")
        pts, stop_idx = _unroll(wp, self.closed, self.laps, sorted(dwell))
        hts = None if heights is None else _unroll(heights[:, None], self.closed, self.laps, [])[0][:, 0]
        geom = build_path(pts, self.turn_radius_m, self.clothoid_length_m, stop_idx, hts)
        limits = self._limits(next(iter(dwell.values()), 0.0))
        return self._finish(PathTrajectory(origin, geom, limits, start_gps_s))


class KartLoopConfig(_MotionConfig):
    """Kart laps around a rectangular car-park loop (default: Torino campus, 45.0625 N 7.6622 E),
    as many laps as fill ``duration_s``, with a stop of ``stop_dwell_s`` once per lap."""

    type: Literal["kart-loop"] = "kart-loop"
    center: tuple[float, float, float] = (45.0625, 7.6622, 250.0)
    length_m: float = Field(40.0, gt=0.0)
    width_m: float = Field(20.0, gt=0.0)
    orientation_deg: float = 0.0  # direction of the long side, clockwise from north
    max_speed_mps: float = Field(1.0, gt=0.0)
    accel_mps2: float = Field(0.3, gt=0.0)
    decel_mps2: float = Field(0.3, gt=0.0)
    max_lateral_accel_mps2: float = Field(0.3, gt=0.0)
    turn_radius_m: float = Field(4.0, gt=0.0)
    clothoid_length_m: float = Field(2.0, gt=0.0)
    stop_dwell_s: float = Field(5.0, gt=0.0)

    def build(self, start_gps_s: float, duration_s: float) -> PathTrajectory:
        _check_position(self.center)
        a, b, th = self.length_m / 2, self.width_m / 2, np.radians(self.orientation_deg)
        local = np.array([[0.0, -b], [a, -b], [a, b], [-a, b], [-a, -b]])  # along, across
        fwd, right = np.array([np.sin(th), np.cos(th)]), np.array([np.cos(th), -np.sin(th)])
        corners = local[:, :1] * fwd + local[:, 1:] * right
        lap_m = 2 * (self.length_m + self.width_m)
        laps = int(np.ceil(duration_s * self.max_speed_mps / lap_m)) + 1
        pts, stops = _unroll(corners[1:], True, laps, [0])
        geom = build_path(pts, self.turn_radius_m, self.clothoid_length_m, stops)
        return self._finish(PathTrajectory(self.center, geom, self._limits(self.stop_dwell_s), start_gps_s))


class UrbanGridConfig(_MotionConfig):
    """Drive through a street grid (default: Helsinki centre, 60.1699 N 24.9384 E): rows of
    ``blocks_per_row`` blocks of ``block_m`` joined by right-angle turns (a lawn-mower route),
    a traffic stop of ``stop_dwell_s`` at every ``stop_every``-th intersection."""

    type: Literal["urban-grid"] = "urban-grid"
    origin: tuple[float, float, float] = (60.1699, 24.9384, 20.0)
    block_m: float = Field(100.0, gt=0.0)
    blocks_per_row: int = Field(4, ge=1)
    grid_rotation_deg: float = 0.0  # 0: rows run east-west; positive turns the grid clockwise
    max_speed_mps: float = Field(12.0, gt=0.0)
    accel_mps2: float = Field(1.5, gt=0.0)
    decel_mps2: float = Field(2.0, gt=0.0)
    max_lateral_accel_mps2: float = Field(2.5, gt=0.0)
    turn_radius_m: float = Field(6.0, gt=0.0)
    clothoid_length_m: float = Field(4.0, gt=0.0)
    stop_every: int = Field(3, ge=1)
    stop_dwell_s: float = Field(15.0, gt=0.0)

    def build(self, start_gps_s: float, duration_s: float) -> PathTrajectory:
        _check_position(self.origin)
        rows = int(np.ceil(duration_s * self.max_speed_mps / ((self.blocks_per_row + 1) * self.block_m))) + 1
        pts = [np.zeros(2)]
        for r in range(rows):
            sign = 1.0 if r % 2 == 0 else -1.0
            for _ in range(self.blocks_per_row):
                pts.append(pts[-1] + [sign * self.block_m, 0.0])
            pts.append(pts[-1] + [0.0, self.block_m])
        th = np.radians(self.grid_rotation_deg)
        rot = np.array([[np.cos(th), np.sin(th)], [-np.sin(th), np.cos(th)]])
        pts = np.asarray(pts) @ rot.T
        stops = list(range(self.stop_every, len(pts) - 1, self.stop_every))
        geom = build_path(pts, self.turn_radius_m, self.clothoid_length_m, stops)
        return self._finish(PathTrajectory(self.origin, geom, self._limits(self.stop_dwell_s), start_gps_s))


TrajectoryConfig = Annotated[StaticConfig | WaypointsConfig | KartLoopConfig | UrbanGridConfig,
                             Field(discriminator="type")]


def _check_position(lla) -> None:
    lat, lon, h = lla
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 360.0 and -1000.0 <= h <= 1e5):
        raise ConfigError(f"trajectory position {list(lla)}: need lat in [-90, 90] deg, "
                          "lon in [-180, 360] deg, h in [-1000, 100000] m")


def _unroll(wp: np.ndarray, closed: bool, laps: int, stops: list[int]) -> tuple[np.ndarray, list[int]]:
    """Closed loops start mid-way along the last→first leg and repeat ``laps`` times; returns the
    point list and the indices (into it) where stops fall."""
    if not closed:
        return wp, stops
    k = len(wp)
    mid = 0.5 * (wp[-1] + wp[0])
    pts = [mid] + [wp[i % k] for i in range(laps * k)] + [mid]
    return np.asarray(pts), [1 + lap * k + s for lap in range(laps) for s in stops]


def reference_rows(trajectory: Trajectory, t_gps_s) -> np.ndarray:
    """Reference trajectory rows (REFERENCE_DTYPE) at the given GPS times."""
    st = trajectory.state(t_gps_s)
    rows = np.empty(len(st.t_gps_s), dtype=REFERENCE_DTYPE)
    rows["t_gps_s"] = st.t_gps_s
    for k, (p, v) in enumerate(zip("xyz", ("vx", "vy", "vz"), strict=True)):
        rows[f"{p}_m"] = st.pos_ecef_m[:, k]
        rows[f"{v}_mps"] = st.vel_ecef_mps[:, k]
    for k, name in enumerate(("roll", "pitch", "yaw")):
        rows[f"{name}_rad"] = st.rpy_rad[:, k]
    return rows
