"""Strapdown INS mechanization in ECEF (Groves §5.2), its exact inverse, and IMU compensation.

One step from t_{k-1} to t_k = t_{k-1} + τ consumes the IMU row stamped t_k, which holds the
mean specific force f_b and angular rate ω_ib_b over (t_{k-1}, t_k]; the increments are
Δv = f_b τ and Δθ = ω_ib_b τ. With Ω_ie the Earth rate about ECEF z:

    C_b_e(k)  = R_z(−ω_ie τ) · C_b_e(k−1) · exp([Δθ×])                 attitude (Earth rate removed)
    C̄_b_e     = R_z(−ω_ie τ/2) · C_b_e(k−1) · exp([Δθ/2×])             mid-interval attitude
    r̄         = r(k−1) + v(k−1) τ/2
    v(k)      = v(k−1) + C̄_b_e Δv + (g(r̄) − 2 Ω_ie v(k−1)) τ            Coriolis and gravity
    r(k)      = r(k−1) + (v(k−1) + v(k)) τ/2                            trapezoidal position

The attitude update is exact for any Δθ (no small-angle truncation); C̄ rotates the velocity
increment by the mid-interval attitude, which is the second-order sculling-free form for
smooth motion. ``synth.imu.imu_increments_from_truth`` solves the same equations for Δθ and Δv
given a true trajectory, so the noise-free simulated IMU is reproduced by this mechanization to
rounding plus the O(τ³) trapezoidal position error (docs/sensors.md; test_ins.py).

``mechanize`` runs many steps in the numba kernel ``replaybench.kernels.ins.mechanize_kernel``;
``mechanize_reference`` is its numpy twin (same arguments, same results within 1e-9 m)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from replaybench.core.constants import OMEGA_E_DOT_RADPS
from replaybench.core.errors import InputFormatError
from replaybench.core.gravity import gravity_ecef
from replaybench.core.rotations import OMEGA_IE_E_RADPS, rot_z, so3_exp

__all__ = [
    "InsState",
    "ImuCorrection",
    "InsTrack",
    "imu_arrays",
    "compensate_imu",
    "ins_step",
    "mechanize_reference",
    "mechanize",
]


@dataclass(slots=True)
class InsState:
    """Navigation state at ``t_gps_s``: ECEF position [m], ECEF velocity [m/s], body→ECEF DCM."""

    t_gps_s: float
    pos_ecef_m: np.ndarray  # (3,)
    vel_ecef_mps: np.ndarray  # (3,)
    C_b_e: np.ndarray  # (3, 3)

    def copy(self) -> InsState:
        return InsState(self.t_gps_s, self.pos_ecef_m.copy(), self.vel_ecef_mps.copy(), self.C_b_e.copy())


@dataclass(slots=True)
class ImuCorrection:
    """IMU error estimates to remove before mechanizing (e.g. the filter's bias states).

    The sensor model is ``meas = (1 + scale) * true + bias``, so compensation is
    ``true = (meas − bias) / (1 + scale)``, per axis."""

    accel_bias_mps2: np.ndarray = field(default_factory=lambda: np.zeros(3))
    gyro_bias_radps: np.ndarray = field(default_factory=lambda: np.zeros(3))
    accel_scale: np.ndarray = field(default_factory=lambda: np.zeros(3))  # fractional, 1e-6 = 1 ppm
    gyro_scale: np.ndarray = field(default_factory=lambda: np.zeros(3))


@dataclass(slots=True)
class InsTrack:
    """States after each mechanized step: t (N,), position (N, 3), velocity (N, 3), C_b_e (N, 3, 3)."""

    t_gps_s: np.ndarray
    pos_ecef_m: np.ndarray
    vel_ecef_mps: np.ndarray
    C_b_e: np.ndarray


def imu_arrays(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Time stamps (N,), specific force (N, 3) and angular rate (N, 3) of ``core.sensors.IMU_DTYPE``
    rows, the arrays ``mechanize`` takes."""
    f = np.stack([rows[f"f_{a}_mps2"] for a in "xyz"], axis=-1)
    w = np.stack([rows[f"w_{a}_radps"] for a in "xyz"], axis=-1)
    return rows["t_gps_s"], f, w


def compensate_imu(
    f_b_mps2: np.ndarray, w_b_radps: np.ndarray, correction: ImuCorrection | None
) -> tuple[np.ndarray, np.ndarray]:
    """Remove bias and scale-factor estimates from specific force and angular rate, shape (..., 3)."""
    if correction is None:
        return np.asarray(f_b_mps2, dtype=float), np.asarray(w_b_radps, dtype=float)
    f = (np.asarray(f_b_mps2, dtype=float) - correction.accel_bias_mps2) / (1.0 + correction.accel_scale)
    w = (np.asarray(w_b_radps, dtype=float) - correction.gyro_bias_radps) / (1.0 + correction.gyro_scale)
    return f, w


def ins_step(state: InsState, f_b_mps2: np.ndarray, w_b_radps: np.ndarray, dt_s: float) -> InsState:
    """One mechanization step (module docstring) from ``state`` over ``dt_s`` seconds; pure."""
    dth = np.asarray(w_b_radps, dtype=float) * dt_s
    dv = np.asarray(f_b_mps2, dtype=float) * dt_s
    C = state.C_b_e
    c_new = rot_z(-OMEGA_E_DOT_RADPS * dt_s) @ C @ so3_exp(dth)
    c_mid = rot_z(-0.5 * OMEGA_E_DOT_RADPS * dt_s) @ C @ so3_exp(0.5 * dth)
    r, v = state.pos_ecef_m, state.vel_ecef_mps
    g = gravity_ecef(r + 0.5 * dt_s * v)
    v_new = v + c_mid @ dv + (g - 2.0 * np.cross(OMEGA_IE_E_RADPS, v)) * dt_s
    r_new = r + 0.5 * dt_s * (v + v_new)
    return InsState(state.t_gps_s + dt_s, r_new, v_new, c_new)


def mechanize_reference(
    pos0_ecef_m: np.ndarray,
    vel0_ecef_mps: np.ndarray,
    C0_b_e: np.ndarray,
    f_b_mps2: np.ndarray,
    w_b_radps: np.ndarray,
    dt_s: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mechanize N steps (numpy loop). f, w (N, 3), dt (N,) → position (N, 3), velocity (N, 3),
    C_b_e (N, 3, 3) after each step. Same signature as the numba kernel."""
    n = len(dt_s)
    pos, vel, dcm = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3, 3))
    st = InsState(
        0.0, np.asarray(pos0_ecef_m, float), np.asarray(vel0_ecef_mps, float), np.asarray(C0_b_e, float)
    )
    for k in range(n):
        st = ins_step(st, f_b_mps2[k], w_b_radps[k], float(dt_s[k]))
        pos[k], vel[k], dcm[k] = st.pos_ecef_m, st.vel_ecef_mps, st.C_b_e
    return pos, vel, dcm


def _step_intervals(state: InsState, t_gps_s: np.ndarray) -> np.ndarray:
    t = np.asarray(t_gps_s, dtype=float)
    if t.ndim != 1:
        raise InputFormatError(f"IMU timestamps must be 1-D, got shape {t.shape}")
    dt = np.diff(np.concatenate([[state.t_gps_s], t]))
    if dt.size and not np.all(dt > 0.0):
        k = int(np.argmax(dt <= 0.0))
        raise InputFormatError(
            f"IMU timestamps must increase after the state time {state.t_gps_s:.6f} s; "
            f"row {k} at {t[k]:.6f} s does not"
        )
    return dt


def mechanize(
    state: InsState,
    t_gps_s: np.ndarray,
    f_b_mps2: np.ndarray,
    w_b_radps: np.ndarray,
    correction: ImuCorrection | None = None,
    *,
    use_kernel: bool = True,
) -> tuple[InsState, InsTrack]:
    """Propagate ``state`` through IMU rows stamped ``t_gps_s`` (N,) with f, w (N, 3).

    Returns the final state and the track of states after every row. Rows are compensated with
    ``correction`` first. ``use_kernel=False`` runs the numpy reference instead of numba."""
    dt = _step_intervals(state, t_gps_s)
    f, w = compensate_imu(f_b_mps2, w_b_radps, correction)
    if f.shape != (len(dt), 3) or w.shape != (len(dt), 3):
        raise InputFormatError(f"specific force and rate must be ({len(dt)}, 3), got {f.shape}, {w.shape}")
    if len(dt) == 0:
        empty = InsTrack(np.empty(0), np.empty((0, 3)), np.empty((0, 3)), np.empty((0, 3, 3)))
        return state.copy(), empty
    if use_kernel:
        from replaybench.kernels.ins import mechanize_kernel

        pos, vel, dcm = mechanize_kernel(
            state.pos_ecef_m.astype(float),
            state.vel_ecef_mps.astype(float),
            np.ascontiguousarray(state.C_b_e, dtype=float),
            np.ascontiguousarray(f),
            np.ascontiguousarray(w),
            dt,
        )
    else:
        pos, vel, dcm = mechanize_reference(state.pos_ecef_m, state.vel_ecef_mps, state.C_b_e, f, w, dt)
    t = np.asarray(t_gps_s, dtype=float)
    final = InsState(float(t[-1]), pos[-1].copy(), vel[-1].copy(), dcm[-1].copy())
    return final, InsTrack(t.copy(), pos, vel, dcm)
