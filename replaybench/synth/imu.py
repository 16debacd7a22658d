"""IMU simulator: body-frame specific force and angular rate from a trajectory, plus errors.

Truth: row k, stamped t_k = t0 + k / rate_hz, holds the mean specific force f_b and mean
angular rate ω_ib_b over (t_{k−1}, t_k]. They come from the exact inverse of the ECEF
mechanization (``imu_increments_from_truth`` below) applied to the
trajectory's attitude DCMs, velocities and positions at consecutive epochs, so gravity
(J2 + centrifugal) and Earth rotation (ω_ib = ω_ie + ω_eb) are included and mechanizing the
noise-free rows reproduces the trajectory.

Errors per axis (independent, seeded): measured = (1 + s) · true + b_on + b_gm(t) + n, with
s the scale-factor error and b_on the turn-on bias (both drawn once), b_gm a first-order
Gauss–Markov bias of stationary σ_b = 0.664 · B / 0.618 (its Allan peak equals the flicker
floor of the datasheet bias instability B, replaybench.dsp.allan) and n white noise of
density N (σ = N √rate per sample; Allan deviation N at τ = 1 s)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.signal import lfilter

from replaybench.core.constants import OMEGA_E_DOT_RADPS
from replaybench.core.errors import ConfigError
from replaybench.core.gravity import gravity_ecef
from replaybench.core.rotations import OMEGA_IE_E_RADPS, rot_z, so3_exp, so3_log
from replaybench.core.sensors import IMU_DTYPE
from replaybench.dsp.allan import gm_sigma_for_bias_instability
from replaybench.synth.trajectory import Trajectory

__all__ = ["ImuErrorModel", "IMU_GRADES", "ImuConfig", "ImuSimulator", "true_imu", "G0_MPS2",
           "imu_increments_from_truth"]

G0_MPS2 = 9.80665  # standard gravity, for µg conversions [m/s^2]
_DPH = np.pi / 180.0 / 3600.0  # 1 deg/h in rad/s
_UG = 1e-6 * G0_MPS2  # 1 µg in m/s^2


class ImuErrorModel(BaseModel):
    """1σ error parameters, identical on the three axes of each sensor triad (docs/sensors.md)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    gyro_noise_density_dps_rthz: float = Field(ge=0.0)  # angle random walk [deg/s/√Hz]
    gyro_bias_instability_dph: float = Field(ge=0.0)  # B of the Allan floor 0.664 B [deg/h]
    gyro_bias_corr_time_s: float = Field(gt=0.0)
    gyro_turn_on_bias_dph: float = Field(ge=0.0)
    gyro_scale_factor_ppm: float = Field(ge=0.0)
    accel_noise_density_ug_rthz: float = Field(ge=0.0)  # velocity random walk [µg/√Hz]
    accel_bias_instability_ug: float = Field(ge=0.0)
    accel_bias_corr_time_s: float = Field(gt=0.0)
    accel_turn_on_bias_ug: float = Field(ge=0.0)
    accel_scale_factor_ppm: float = Field(ge=0.0)


IMU_GRADES: dict[str, ImuErrorModel] = {
    # Xsens MTi-G-700 class (MTi 100-series gyro/accel figures), docs/sensors.md
    "consumer-mems": ImuErrorModel(
        gyro_noise_density_dps_rthz=0.01, gyro_bias_instability_dph=10.0, gyro_bias_corr_time_s=100.0,
        gyro_turn_on_bias_dph=72.0, gyro_scale_factor_ppm=1000.0,
        accel_noise_density_ug_rthz=60.0, accel_bias_instability_ug=15.0, accel_bias_corr_time_s=100.0,
        accel_turn_on_bias_ug=500.0, accel_scale_factor_ppm=1000.0),
    # Honeywell HG1700 class tactical IMU (1 deg/h, 0.125 deg/√h, 1 mg, 0.065 ft/s/√h), docs/sensors.md
    "tactical": ImuErrorModel(
        gyro_noise_density_dps_rthz=0.125 / 60.0, gyro_bias_instability_dph=1.0, gyro_bias_corr_time_s=300.0,
        gyro_turn_on_bias_dph=1.0, gyro_scale_factor_ppm=150.0,
        accel_noise_density_ug_rthz=0.065 * 0.3048 / 60.0 / _UG, accel_bias_instability_ug=50.0,
        accel_bias_corr_time_s=300.0, accel_turn_on_bias_ug=1000.0, accel_scale_factor_ppm=300.0),
    "ideal": ImuErrorModel(
        gyro_noise_density_dps_rthz=0.0, gyro_bias_instability_dph=0.0, gyro_bias_corr_time_s=1.0,
        gyro_turn_on_bias_dph=0.0, gyro_scale_factor_ppm=0.0, accel_noise_density_ug_rthz=0.0,
        accel_bias_instability_ug=0.0, accel_bias_corr_time_s=1.0, accel_turn_on_bias_ug=0.0,
        accel_scale_factor_ppm=0.0),
}


class ImuConfig(BaseModel):
    """``{grade: consumer-mems, rate_hz: 400, <any ImuErrorModel field>: value}``: a named grade
    with per-field overrides."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    grade: Literal["consumer-mems", "tactical", "ideal"] = "consumer-mems"
    rate_hz: float = Field(400.0, gt=0.0, le=10_000.0)
    gyro_noise_density_dps_rthz: float | None = Field(None, ge=0.0)
    gyro_bias_instability_dph: float | None = Field(None, ge=0.0)
    gyro_bias_corr_time_s: float | None = Field(None, gt=0.0)
    gyro_turn_on_bias_dph: float | None = Field(None, ge=0.0)
    gyro_scale_factor_ppm: float | None = Field(None, ge=0.0)
    accel_noise_density_ug_rthz: float | None = Field(None, ge=0.0)
    accel_bias_instability_ug: float | None = Field(None, ge=0.0)
    accel_bias_corr_time_s: float | None = Field(None, gt=0.0)
    accel_turn_on_bias_ug: float | None = Field(None, ge=0.0)
    accel_scale_factor_ppm: float | None = Field(None, ge=0.0)

    def error_model(self) -> ImuErrorModel:
        base = IMU_GRADES[self.grade]
        fields = ImuErrorModel.model_fields
        over = {k: v for k, v in self.model_dump().items() if k in fields and v is not None}
        return base.model_copy(update=over)


def true_imu(trajectory: Trajectory, t_prev_gps_s: float,
             t_gps_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Noise-free mean f_b [m/s^2] and ω_ib_b [rad/s], (N, 3), over the intervals ending at
    ``t_gps_s`` (N,), the first starting at ``t_prev_gps_s``."""
    epochs = np.concatenate([[t_prev_gps_s], np.asarray(t_gps_s, dtype=float)])
    st = trajectory.state(epochs)
    return imu_increments_from_truth(st.pos_ecef_m, st.vel_ecef_mps, st.C_b_e, np.diff(epochs))


@dataclass(slots=True)
class _TriadErrors:
    """Error state of one sensor triad (3 axes) between batches."""

    scale: np.ndarray  # (3,) fractional
    turn_on: np.ndarray  # (3,) SI units
    gm: np.ndarray  # (3,) current Gauss-Markov bias, SI units
    gm_sigma: float
    phi: float  # exp(-τ0 / T)
    white_sigma: float  # per-sample σ of the white noise, SI units
    rng_gm: np.random.Generator
    rng_white: np.random.Generator

    def apply(self, truth: np.ndarray) -> np.ndarray:
        n = truth.shape[0]
        drive = self.rng_gm.standard_normal((n, 3)) * (self.gm_sigma * np.sqrt(1.0 - self.phi**2))
        gm, _ = lfilter([1.0], [1.0, -self.phi], drive, axis=0, zi=(self.phi * self.gm)[None, :])
        if n:
            self.gm = gm[-1].copy()
        white = self.rng_white.standard_normal((n, 3)) * self.white_sigma
        return (1.0 + self.scale) * truth + self.turn_on + gm + white


def _triad(rng_init, seeds, rate_hz, density, instability, corr_s, turn_on, sf_ppm) -> _TriadErrors:
    gm_sigma = gm_sigma_for_bias_instability(instability)
    return _TriadErrors(
        scale=rng_init.standard_normal(3) * sf_ppm * 1e-6,
        turn_on=rng_init.standard_normal(3) * turn_on,
        gm=rng_init.standard_normal(3) * gm_sigma,
        gm_sigma=gm_sigma, phi=float(np.exp(-1.0 / (rate_hz * corr_s))),
        white_sigma=density * np.sqrt(rate_hz),
        rng_gm=np.random.default_rng(seeds[0]), rng_white=np.random.default_rng(seeds[1]))


class ImuSimulator:
    """Streams IMU rows (IMU_DTYPE) at t0 + k / rate_hz, k = 1, 2, ...; call ``rows`` with
    consecutive index ranges. Same seed → bit-identical rows whatever the batch split."""

    def __init__(self, trajectory: Trajectory, config: ImuConfig, t0_gps_s: float,
                 seed: np.random.SeedSequence | int):
        self.trajectory, self.config, self.t0_gps_s = trajectory, config, float(t0_gps_s)
        ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        init, g_gm, g_w, a_gm, a_w = ss.spawn(5)
        rng_init = np.random.default_rng(init)
        m, r = config.error_model(), config.rate_hz
        self.gyro = _triad(rng_init, (g_gm, g_w), r, np.radians(m.gyro_noise_density_dps_rthz),
                           m.gyro_bias_instability_dph * _DPH, m.gyro_bias_corr_time_s,
                           m.gyro_turn_on_bias_dph * _DPH, m.gyro_scale_factor_ppm)
        self.accel = _triad(rng_init, (a_gm, a_w), r, m.accel_noise_density_ug_rthz * _UG,
                            m.accel_bias_instability_ug * _UG, m.accel_bias_corr_time_s,
                            m.accel_turn_on_bias_ug * _UG, m.accel_scale_factor_ppm)
        self._next_k = 1

    def epoch(self, k) -> np.ndarray:
        return self.t0_gps_s + np.asarray(k, dtype=float) / self.config.rate_hz

    def rows(self, k_first: int, k_last: int) -> np.ndarray:
        """Rows for epoch indices k_first..k_last inclusive (k_first must follow the last call)."""
        if k_first != self._next_k:
            raise ValueError(f"IMU rows must be requested in order: expected k={self._next_k}, got {k_first}")
        k = np.arange(k_first, k_last + 1)
        t = self.epoch(k)
        f_true, w_true = true_imu(self.trajectory, float(self.epoch(k_first - 1)), t)
        f, w = self.accel.apply(f_true), self.gyro.apply(w_true)
        self._next_k = k_last + 1
        out = np.empty(k.size, dtype=IMU_DTYPE)
        out["t_gps_s"] = t
        for i, ax in enumerate("xyz"):
            out[f"f_{ax}_mps2"] = f[:, i]
            out[f"w_{ax}_radps"] = w[:, i]
        return out

    def true_biases(self) -> dict[str, np.ndarray]:
        """Current bias (turn-on + Gauss–Markov) and scale factors, SI units: for tests and truth logs."""
        return {"accel_bias_mps2": self.accel.turn_on + self.accel.gm,
                "gyro_bias_radps": self.gyro.turn_on + self.gyro.gm,
                "accel_scale": self.accel.scale.copy(), "gyro_scale": self.gyro.scale.copy()}


def imu_increments_from_truth(
    pos_ecef_m: np.ndarray, vel_ecef_mps: np.ndarray, C_b_e: np.ndarray, dt_s: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Inverse mechanization: true states at N+1 epochs → mean f_b [m/s^2] and ω_ib_b [rad/s] of
    the N intervals, shapes (N, 3), such that ``mechanize`` reproduces the velocity and attitude
    exactly (the equations of ``receiver.fusion.ins.ins_step``). pos, vel (N+1, 3),
    C_b_e (N+1, 3, 3), dt (N,)."""
    dt = np.asarray(dt_s, dtype=float)
    if pos_ecef_m.shape[0] != dt.size + 1:
        raise ConfigError(f"need N+1 = {dt.size + 1} truth epochs for N intervals, got {pos_ecef_m.shape[0]}")
    c0, c1 = C_b_e[:-1], C_b_e[1:]
    e = np.swapaxes(c0, -1, -2) @ rot_z(OMEGA_E_DOT_RADPS * dt) @ c1
    dth = so3_log(e)
    c_mid = rot_z(-0.5 * OMEGA_E_DOT_RADPS * dt) @ c0 @ so3_exp(0.5 * dth)
    v0 = vel_ecef_mps[:-1]
    g = gravity_ecef(pos_ecef_m[:-1] + 0.5 * dt[:, None] * v0)
    dv_e = vel_ecef_mps[1:] - v0 - (g - 2.0 * np.cross(OMEGA_IE_E_RADPS, v0)) * dt[:, None]
    dv_b = np.einsum("nji,nj->ni", c_mid, dv_e)
    return dv_b / dt[:, None], dth / dt[:, None]
