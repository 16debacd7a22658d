"""Non-GNSS aiding measurements of the multi-sensor filter (``tc-ms``, ``utc-ms``).

All rows use the error convention of ``error_model`` (truth − estimate). The body-frame
velocity v_b = C_b_eᵀ v of a land vehicle linearises as (Groves §16.4.2)

    v_b,true ≈ v̂_b + C_b_eᵀ δv + C_b_eᵀ [v̂×] ψ

which gives the rows of

- the **odometer**: speed along body x, σ² = σ_n² + (σ_scale · v)²;
- the **non-holonomic constraints** (NHC): body y and z velocity are zero;
- the **zero-velocity update** (ZUPT): v = 0 while the odometer reads exactly zero;
- the **zero-angular-rate update** (ZARU): at rest the compensated gyro output minus the
  Earth rate resolved in the body frame is the gyro bias error, ν = ω̂_ib_b − C_b_eᵀ ω_ie, H = I
  on δb_g;
- the **visual gyroscope**: the camera's heading change Δψ_vis over (t_{k−1}, t_k] against the
  INS heading change from the gyros alone; the INS heading error grows as
  d/dt(ψ · d̂) ≈ −d̂ᵀ C_b_e δb_g (d̂ the local down axis), so ν = wrap(Δψ_vis − Δψ_ins) has
  H = −Δt d̂ᵀ C_b_e on δb_g (no state augmentation);
- the **visual odometer**: translation / Δt against the mean INS forward speed of the interval.
Outliers (failed feature matches) are left to the filter's chi-square gate."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from replaybench.core.rotations import OMEGA_IE_E_RADPS
from replaybench.core.sensors import ODOMETER_DTYPE, VISUAL_DTYPE
from replaybench.receiver.fusion.error_model import ATT, BG, N_STATES, VEL, skew3
from replaybench.receiver.fusion.gnss_updates import MeasurementBlock
from replaybench.receiver.fusion.ins import InsState

__all__ = [
    "body_velocity_rows",
    "odometer_block",
    "nhc_block",
    "zupt_block",
    "zaru_block",
    "visual_heading_block",
    "visual_translation_block",
    "wrap_angle_rad",
    "AidingParams",
    "NavContext",
    "AidingQueue",
]


def wrap_angle_rad(a):
    """Wrap angles to (−π, π]."""
    return np.angle(np.exp(1j * np.asarray(a, dtype=float)))


def _block(nu, H, var, kind: str) -> MeasurementBlock:
    nu = np.atleast_1d(np.asarray(nu, dtype=float))
    return MeasurementBlock(
        nu,
        np.asarray(H, dtype=float).reshape(nu.size, N_STATES),
        np.broadcast_to(np.asarray(var, dtype=float), nu.shape).copy(),
        [0] * nu.size,
        [kind] * nu.size,
    )


def body_velocity_rows(ins: InsState) -> tuple[np.ndarray, np.ndarray]:
    """Predicted body-frame velocity v̂_b (3,) and its H rows (3, 18) (module docstring)."""
    ct = ins.C_b_e.T
    H = np.zeros((3, N_STATES))
    H[:, VEL] = ct
    H[:, ATT] = ct @ skew3(ins.vel_ecef_mps)
    return ct @ ins.vel_ecef_mps, H


def odometer_block(ins: InsState, speed_mps: float, noise_mps: float, scale_sigma: float) -> MeasurementBlock:
    """Odometer speed along body x."""
    v_b, H = body_velocity_rows(ins)
    var = noise_mps**2 + (scale_sigma * speed_mps) ** 2
    return _block(speed_mps - v_b[0], H[0], var, "odometer")


def nhc_block(ins: InsState, sigma_mps: float) -> MeasurementBlock:
    """Non-holonomic constraints: zero lateral (y) and vertical (z) body velocity."""
    v_b, H = body_velocity_rows(ins)
    return _block(-v_b[1:], H[1:], sigma_mps**2, "nhc")


def zupt_block(ins: InsState, sigma_mps: float) -> MeasurementBlock:
    """Zero velocity (ECEF), while stopped."""
    H = np.zeros((3, N_STATES))
    H[:, VEL] = np.eye(3)
    return _block(-ins.vel_ecef_mps, H, sigma_mps**2, "zupt")


def zaru_block(ins: InsState, mean_rate_b_radps: np.ndarray, sigma_radps: float) -> MeasurementBlock:
    """Zero angular rate w.r.t. the Earth, from the mean compensated gyro output while stopped."""
    H = np.zeros((3, N_STATES))
    H[:, BG] = np.eye(3)
    nu = np.asarray(mean_rate_b_radps, dtype=float) - ins.C_b_e.T @ OMEGA_IE_E_RADPS
    return _block(nu, H, sigma_radps**2, "zaru")


def visual_heading_block(
    ins: InsState,
    down_e: np.ndarray,
    dt_s: float,
    dheading_vis_rad: float,
    dheading_ins_rad: float,
    sigma_rad: float,
) -> MeasurementBlock:
    """Visual heading change against the gyro-only INS heading change over ``dt_s``."""
    H = np.zeros(N_STATES)
    H[BG] = -dt_s * (np.asarray(down_e, dtype=float) @ ins.C_b_e)
    return _block(wrap_angle_rad(dheading_vis_rad - dheading_ins_rad), H, sigma_rad**2, "visual_heading")


def visual_translation_block(
    ins: InsState, dt_s: float, translation_m: float, mean_forward_mps: float, sigma_m: float
) -> MeasurementBlock:
    """Visual translation over ``dt_s`` as a mean forward speed."""
    _, H = body_velocity_rows(ins)
    return _block(translation_m / dt_s - mean_forward_mps, H[0], (sigma_m / dt_s) ** 2, "visual_translation")


# ----------------------------------------------------------------------------- scheduling
@dataclass(frozen=True, slots=True)
class AidingParams:
    """Which aiding updates run and their noise (from ``tc_config.TcConfig``)."""

    use_odometer: bool
    use_nhc: bool
    use_zero_velocity: bool
    use_visual: bool
    odometer_noise_mps: float
    odometer_scale_sigma: float
    nhc_rate_hz: float
    nhc_sigma_mps: float
    zupt_sigma_mps: float
    zaru_sigma_radps: float
    visual_heading_sigma_rad: float
    visual_translation_sigma_m: float


@dataclass(slots=True)
class NavContext:
    """What the aiding rows need from the navigator at an event time."""

    ins: InsState
    down_e: np.ndarray  # local down axis in ECEF (3,)
    yaw_rad: float  # INS heading in the local level frame
    mean_rate_b_radps: np.ndarray  # compensated gyro mean over the last mechanized chunk (3,)


_ODO, _VIS, _NHC = 0, 1, 2
_TOL_S = 1e-6  # time-stamp tolerance [s]
_STOP_GAP_S = 2.0  # two zero odometer rows closer than this bracket a stop [s]


class AidingQueue:
    """Buffers odometer and camera rows, emits the aiding events due up to a time grouped per time
    stamp, and turns a group into measurement blocks (ZUPT + ZARU while stopped, NHC otherwise)."""

    def __init__(self, params: AidingParams):
        self.p = params
        self._odo = np.empty(0, ODOMETER_DTYPE)
        self._vis = np.empty(0, VISUAL_DTYPE)
        self._last_odo: tuple[float, float] | None = None
        self._next_nhc_t = np.inf
        self._vis_ref: tuple[float, float, float] | None = None  # (t, yaw, forward speed)

    def add(self, topic: str, rows: np.ndarray) -> None:
        if topic == "/odometer":
            self._odo = np.concatenate([self._odo, rows.astype(ODOMETER_DTYPE, copy=False)])
        elif topic == "/visual":
            self._vis = np.concatenate([self._vis, rows.astype(VISUAL_DTYPE, copy=False)])

    def start(self, t_gps_s: float) -> None:
        """Constraint updates (NHC / ZUPT) tick from ``t_gps_s`` on."""
        self._next_nhc_t = t_gps_s

    def shift_reference_yaw(self, dyaw_rad: float) -> None:
        """The navigator corrected its heading: the visual reference heading moves with it."""
        if self._vis_ref is not None:
            t, yaw, fwd = self._vis_ref
            self._vis_ref = (t, yaw + dyaw_rad, fwd)

    def due(self, t_gps_s: float) -> list[tuple[float, list[tuple[int, object]]]]:
        """Events stamped up to ``t_gps_s``: [(t_event, [(kind, row), ...]), ...] in time order."""
        events: list[tuple[float, int, object]] = []
        if self.p.use_odometer or self.p.use_zero_velocity:
            n = int(np.searchsorted(self._odo["t_gps_s"], t_gps_s + _TOL_S, side="right"))
            events += [(float(r["t_gps_s"]), _ODO, r) for r in self._odo[:n]]
        if self.p.use_visual:
            n = int(np.searchsorted(self._vis["t_gps_s"], t_gps_s + _TOL_S, side="right"))
            events += [(float(r["t_gps_s"]), _VIS, r) for r in self._vis[:n]]
            self._vis = self._vis[n:]
        while self._next_nhc_t <= t_gps_s + _TOL_S:
            events.append((self._next_nhc_t, _NHC, None))
            self._next_nhc_t += 1.0 / self.p.nhc_rate_hz
        events.sort(key=lambda e: (e[0], e[1]))
        groups: list[tuple[float, list[tuple[int, object]]]] = []
        for t_ev, kind, row in events:
            if groups and t_ev <= groups[-1][0] + _TOL_S:
                groups[-1][1].append((kind, row))
            else:
                groups.append((t_ev, [(kind, row)]))
        return groups

    def blocks(
        self, t_gps_s: float, group: list[tuple[int, object]], ctx: NavContext
    ) -> list[MeasurementBlock]:
        """Measurement blocks of one group of events at ``t_gps_s``."""
        out: list[MeasurementBlock] = []
        for kind, row in group:
            if kind == _ODO:
                out += self._odometer(t_gps_s, row, ctx)
            elif kind == _VIS:
                out += self._visual(t_gps_s, row, ctx)
            else:
                out += self._constraints(t_gps_s, ctx)
        return out

    def _stopped(self, t: float) -> bool:
        """Odometer rows at or before and after ``t`` both read exactly zero."""
        if self._last_odo is None or self._last_odo[1] != 0.0:
            return False
        nxt = self._odo[self._odo["t_gps_s"] >= t - _TOL_S]
        return bool(
            nxt.size and nxt["speed_mps"][0] == 0.0 and nxt["t_gps_s"][0] - self._last_odo[0] < _STOP_GAP_S
        )

    def _odometer(self, t: float, row, ctx: NavContext) -> list[MeasurementBlock]:
        self._odo = self._odo[self._odo["t_gps_s"] > t + _TOL_S]
        speed = float(row["speed_mps"])
        self._last_odo = (t, speed)
        if not (self.p.use_odometer and speed != 0.0):
            return []
        return [odometer_block(ctx.ins, speed, self.p.odometer_noise_mps, self.p.odometer_scale_sigma)]

    def _constraints(self, t: float, ctx: NavContext) -> list[MeasurementBlock]:
        if self.p.use_zero_velocity and self._stopped(t):
            return [
                zupt_block(ctx.ins, self.p.zupt_sigma_mps),
                zaru_block(ctx.ins, ctx.mean_rate_b_radps, self.p.zaru_sigma_radps),
            ]
        return [nhc_block(ctx.ins, self.p.nhc_sigma_mps)] if self.p.use_nhc else []

    def _visual(self, t: float, row, ctx: NavContext) -> list[MeasurementBlock]:
        fwd = float((ctx.ins.C_b_e.T @ ctx.ins.vel_ecef_mps)[0])
        ref, self._vis_ref = self._vis_ref, (t, ctx.yaw_rad, fwd)
        if ref is None or not 0.0 < t - ref[0] < 1.0:
            return []
        dt = t - ref[0]
        heading = visual_heading_block(
            ctx.ins,
            ctx.down_e,
            dt,
            float(row["dheading_rad"]),
            ctx.yaw_rad - ref[1],
            self.p.visual_heading_sigma_rad,
        )
        trans = visual_translation_block(
            ctx.ins, dt, float(row["translation_m"]), 0.5 * (fwd + ref[2]), self.p.visual_translation_sigma_m
        )
        return [heading, trans]
