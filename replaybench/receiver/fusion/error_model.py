"""The 18-state INS/GNSS error model in ECEF (psi-angle form), continuous time.

State vector δx (error = truth − estimate, so a correction *adds* the estimate):

    index   state                                     unit
    0:3     δr   position error, ECEF                 m
    3:6     δv   velocity error, ECEF                 m/s
    6:9     ψ    attitude error, ECEF (C_true ≈ (I + [ψ×]) C_est)   rad
    9:12    δb_a accelerometer bias error, body       m/s²
    12:15   δb_g gyro bias error, body                rad/s
    15      δb_G receiver clock bias (GPS time), ×c   m
    16      δb_E receiver clock bias (Galileo time), ×c  m
    17      δd   receiver clock drift, ×c             m/s

Dynamics (derived from the ECEF mechanization of ``fusion.ins``, Groves §14.2.3 with the sign
of the truth − estimate convention; f̂ is the compensated specific force, C = Ĉ_b_e):

    δṙ  = δv
    δv̇  = −[(C f̂)×] ψ − 2 Ω_ie δv + Γ δr − C δb_a − C n_a
    ψ̇   = −Ω_ie ψ − C δb_g − C n_g
    δḃ  = −δb / τ + w_b                     (first-order Gauss–Markov, each bias axis)
    δḃ_G = δd + w_φ,  δḃ_E = δd + w_φ,  δḋ = w_f   (two-state clock; one oscillator, so
                                                    both time scales share the phase noise)

Γ = ∂g/∂r = −μ/|r|³ (I − 3 r̂ r̂ᵀ) + diag(ω_ie², ω_ie², 0) is the gravity gradient. The noise
vector is w = (n_a, n_g, w_ba, w_bg, w_φ, w_f), 14 components, with the power spectral
densities of :class:`ProcessNoise`."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from replaybench.core.constants import OMEGA_E_DOT_RADPS
from replaybench.core.gravity import MU_WGS84_M3PS2
from replaybench.core.rotations import OMEGA_IE_E_RADPS, skew

__all__ = [
    "N_STATES",
    "N_NOISE",
    "POS",
    "VEL",
    "ATT",
    "BA",
    "BG",
    "CLK_GPS",
    "CLK_GAL",
    "DRIFT",
    "ProcessNoise",
    "skew3",
    "gravity_gradient",
    "error_dynamics",
    "noise_input",
    "noise_psd",
]

N_STATES = 18
N_NOISE = 14
POS, VEL, ATT, BA, BG = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12), slice(12, 15)
CLK_GPS, CLK_GAL, DRIFT = 15, 16, 17

_OMEGA_IE = skew(OMEGA_IE_E_RADPS)  # [ω_ie×] in ECEF
_EYE3 = np.eye(3)
_CENTRIFUGAL = np.diag([OMEGA_E_DOT_RADPS**2, OMEGA_E_DOT_RADPS**2, 0.0])  # ∂(−Ω Ω r)/∂r


@dataclass(frozen=True, slots=True)
class ProcessNoise:
    """Continuous-time noise parameters of the error model (SI units)."""

    accel_noise_density_mps2_rthz: float  # velocity random walk (white specific-force noise)
    gyro_noise_density_radps_rthz: float  # angle random walk
    accel_bias_sigma_mps2: float  # stationary σ of the Gauss–Markov accelerometer bias
    accel_bias_corr_time_s: float
    gyro_bias_sigma_radps: float
    gyro_bias_corr_time_s: float
    clock_phase_psd_m2ps: float  # S_φ of the clock bias random walk ×c² [m²/s]
    clock_freq_psd_m2ps3: float  # S_f of the clock drift random walk ×c² [m²/s³]


def skew3(v: np.ndarray) -> np.ndarray:
    """[v×] of one 3-vector (a scalar fast path of ``rotations.skew`` for the 50 Hz loop)."""
    x, y, z = (float(a) for a in v)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def gravity_gradient(pos_ecef_m: np.ndarray) -> np.ndarray:
    """Γ = ∂g/∂r (3, 3) [1/s²] of point-mass gravitation plus the centrifugal term (J2 neglected)."""
    r = np.asarray(pos_ecef_m, dtype=float)
    rn = math.sqrt(float(r @ r))
    u = r / rn
    return -MU_WGS84_M3PS2 / rn**3 * (_EYE3 - 3.0 * np.outer(u, u)) + _CENTRIFUGAL


def error_dynamics(
    pos_ecef_m: np.ndarray, C_b_e: np.ndarray, f_b_mps2: np.ndarray, noise: ProcessNoise
) -> np.ndarray:
    """System matrix F (18, 18) at the current navigation solution (module docstring).
    ``f_b_mps2`` (3,) is the compensated specific force averaged over the propagation interval."""
    F = _constant_part(noise.accel_bias_corr_time_s, noise.gyro_bias_corr_time_s).copy()
    C = np.asarray(C_b_e, dtype=float)
    F[VEL, POS] = gravity_gradient(pos_ecef_m)
    F[VEL, ATT] = -skew3(C @ np.asarray(f_b_mps2, dtype=float))
    F[VEL, BA] = -C
    F[ATT, BG] = -C
    return F


@functools.lru_cache(maxsize=8)
def _constant_part(accel_corr_s: float, gyro_corr_s: float) -> np.ndarray:
    """The blocks of F that do not depend on the navigation solution (read-only)."""
    F = np.zeros((N_STATES, N_STATES))
    F[POS, VEL] = np.eye(3)
    F[VEL, VEL] = -2.0 * _OMEGA_IE
    F[ATT, ATT] = -_OMEGA_IE
    F[BA, BA] = -np.eye(3) / accel_corr_s
    F[BG, BG] = -np.eye(3) / gyro_corr_s
    F[CLK_GPS, DRIFT] = 1.0
    F[CLK_GAL, DRIFT] = 1.0
    F.setflags(write=False)
    return F


def noise_input(C_b_e: np.ndarray) -> np.ndarray:
    """Noise input matrix G (18, 14) mapping w = (n_a, n_g, w_ba, w_bg, w_φ, w_f) to δẋ."""
    G = np.zeros((N_STATES, N_NOISE))
    C = np.asarray(C_b_e, dtype=float)
    G[VEL, 0:3] = -C
    G[ATT, 3:6] = -C
    G[BA, 6:9] = np.eye(3)
    G[BG, 9:12] = np.eye(3)
    G[CLK_GPS, 12] = 1.0
    G[CLK_GAL, 12] = 1.0
    G[DRIFT, 13] = 1.0
    return G


def noise_psd(noise: ProcessNoise) -> np.ndarray:
    """Diagonal power spectral density Q_c (14,) of w; a Gauss–Markov bias of stationary σ and
    correlation time τ is driven by white noise of PSD 2σ²/τ."""
    q_ba = 2.0 * noise.accel_bias_sigma_mps2**2 / noise.accel_bias_corr_time_s
    q_bg = 2.0 * noise.gyro_bias_sigma_radps**2 / noise.gyro_bias_corr_time_s
    return np.concatenate(
        [
            np.full(3, noise.accel_noise_density_mps2_rthz**2),
            np.full(3, noise.gyro_noise_density_radps_rthz**2),
            np.full(3, q_ba),
            np.full(3, q_bg),
            [noise.clock_phase_psd_m2ps, noise.clock_freq_psd_m2ps3],
        ]
    )
