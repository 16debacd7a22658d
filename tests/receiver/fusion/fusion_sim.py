"""Measurement-level scenario generator for the fusion tests (no IQ): GNSS observations from a
synth trajectory and the real broadcast ephemeris, IMU/odometer/visual rows from the sensor
simulators, and the WLS baseline on the same observations.

Pseudorange = geometric range (light time, Sagnac: gnss.orbit.geometric_range) + receiver clock
− c·Δt_sv + Klobuchar + Saastamoinen + white noise whose σ² follows the C/N0 model
σ² = a + b·10^(−C/N0/10); pseudorange rate = central difference of the same geometry + drift −
c·Δṫ_sv + noise; C/N0 = 36 + 14·sin(elevation) dB-Hz. The receiver clock is a two-state random
walk. Everything is seeded."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from replaybench.core.constants import C_MPS
from replaybench.core.frames import azimuth_elevation, ecef_to_enu, ecef_to_geodetic
from replaybench.core.records import Fix, Observation
from replaybench.gnss.atmosphere import klobuchar_delay_m, saastamoinen_delay_m
from replaybench.gnss.orbit import geometric_range, sat_clock
from replaybench.gnss.rinex import default_nav_path, read_nav
from replaybench.receiver.config import PvtConfig
from replaybench.receiver.fusion.gnss_updates import LAMBDA_L1_M, SatelliteSource, cn0_variance
from replaybench.receiver.fusion.snapshot_fix import spp_fix
from replaybench.synth.imu import ImuConfig
from replaybench.synth.odometer import OdometerConfig
from replaybench.synth.sensors import SensorsConfig, generate_sensor_logs
from replaybench.synth.visual import VisualConfig

T0_GPS_S = 2190 * 604800.0 + 518400.0 + 3600.0  # 2022-01-01 01:00 GPS, inside brdc0010.22n
NAV = read_nav(default_nav_path())
PR_A_M2, PR_B_M2HZ = 0.25, 3.0e4  # the default variance model of GnssMeasurementConfig / PvtConfig
PRR_A, PRR_B = 0.0025, 300.0


@dataclass
class SimRun:
    trajectory: object
    epochs: list  # [(t_rx_gps_s, [Observation, ...]), ...]
    sensors: list  # [(topic, rows), ...] in time order
    truth_pos_m: np.ndarray  # (N, 3) at the epochs
    truth_vel_mps: np.ndarray
    clock_m: np.ndarray  # (N,) receiver clock bias ×c
    drift_mps: np.ndarray  # (N,) receiver clock drift ×c


def sensors_config(odometer: bool = True, visual: bool = True) -> SensorsConfig:
    return SensorsConfig(
        imu=ImuConfig(grade="consumer-mems"),
        odometer=OdometerConfig() if odometer else None,
        visual=VisualConfig() if visual else None,
    )


def _clock(n: int, dt: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    s_phi, s_f = 0.01, 0.01  # m²/s, m²/s³
    drift = 0.3 + np.cumsum(rng.standard_normal(n) * np.sqrt(s_f * dt))
    bias = 150.0 + np.cumsum(drift * dt + rng.standard_normal(n) * np.sqrt(s_phi * dt))
    return bias, drift


def make_run(
    traj_config,
    duration_s: float,
    seed: int,
    gnss_rate_hz: float = 10.0,
    blocked=None,
    sensors: SensorsConfig | None = None,
    noise: float = 1.0,
) -> SimRun:
    """``blocked(t_rel_s, prn, el_deg) -> bool`` removes observations (blockage / outage);
    ``noise`` scales the pseudorange and rate noise (0: noise-free observables)."""
    traj = traj_config.build(T0_GPS_S, duration_s)
    sens = list(generate_sensor_logs(traj, T0_GPS_S, duration_s, sensors or sensors_config(), seed))
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0xF05,)))
    t = T0_GPS_S + np.arange(1, int(duration_s * gnss_rate_hz) + 1) / gnss_rate_hz
    pos, vel = traj.position_velocity_ecef(t)
    bias, drift = _clock(t.size, 1.0 / gnss_rate_hz, rng)
    lat, lon, h = ecef_to_geodetic(pos[0])
    per_prn = {}
    for prn in range(1, 33):
        try:
            eph = NAV.select(prn, float(t[0]))
        except Exception:  # noqa: BLE001 - no ephemeris: satellite not simulated
            continue
        _, sp, _ = geometric_range(eph, pos[0], t[0])
        if np.degrees(azimuth_elevation(sp, pos[0])[1]) < 5.0:
            continue
        per_prn[prn] = _observables(eph, t, pos, vel, np.radians(lat), np.radians(lon), h, rng, noise)
    epochs = []
    for k, tk in enumerate(t):
        obs = []
        for prn, (pr, prr, cn0, el) in per_prn.items():
            if blocked is not None and blocked(tk - T0_GPS_S, prn, el[k]):
                continue
            obs.append(
                Observation(
                    float(tk),
                    prn,
                    float(pr[k] + bias[k]),
                    float(-(prr[k] + drift[k]) / LAMBDA_L1_M),
                    0.0,
                    float(cn0[k]),
                    10.0,
                )
            )
        epochs.append((float(tk), obs))
    return SimRun(traj, epochs, sens, pos, vel, bias, drift)


def _observables(eph, t, pos, vel, lat_rad, lon_rad, h_m, rng, noise):
    rng_m, sp, tau = geometric_range(eph, pos, t)
    az, el = azimuth_elevation(sp, pos[0])
    dt_sv, ddt_sv = sat_clock(eph, t - tau)
    atm = klobuchar_delay_m(
        NAV.iono_alpha, NAV.iono_beta, lat_rad, lon_rad, az, el, t
    ) + saastamoinen_delay_m(lat_rad, h_m, el)
    t_p, t_m = t + 0.01, t - 0.01  # use the representable times: float64 GPS seconds step by 2.4e-7 s
    r_p, _, _ = geometric_range(eph, pos + vel * (t_p - t)[:, None], t_p)
    r_m, _, _ = geometric_range(eph, pos + vel * (t_m - t)[:, None], t_m)
    rate = (r_p - r_m) / (t_p - t_m) - C_MPS * ddt_sv
    cn0 = 36.0 + 14.0 * np.sin(el) + 0.3 * rng.standard_normal(t.size)
    pr_sigma = noise * np.sqrt(cn0_variance(cn0, PR_A_M2, PR_B_M2HZ))
    pr = rng_m - C_MPS * dt_sv + atm + rng.standard_normal(t.size) * pr_sigma
    prr = rate + rng.standard_normal(t.size) * noise * np.sqrt(cn0_variance(cn0, PRR_A, PRR_B))
    return pr, prr, cn0, np.degrees(el)


def wls_fixes(run: SimRun, cfg: PvtConfig | None = None) -> list[Fix]:
    """Snapshot C/N0-weighted WLS (gnss.spp) at every epoch: the GNSS-only baseline."""
    cfg = cfg or PvtConfig()
    source = SatelliteSource(NAV)
    out, x0 = [], None
    for t, obs in run.epochs:
        fix = spp_fix(obs, t, source, cfg, x0)
        if fix.valid:
            x0 = fix.ecef_m
        out.append(fix)
    return out


def horizontal_errors(run: SimRun, fixes: list[Fix]) -> tuple[np.ndarray, np.ndarray]:
    """(HPE [m] (N,), valid mask (N,)): NaN HPE where the fix is invalid."""
    hpe = np.full(len(fixes), np.nan)
    valid = np.array([f.valid for f in fixes])
    for k, f in enumerate(fixes):
        if f.valid:
            enu = ecef_to_enu(f.ecef_m, run.truth_pos_m[k])
            hpe[k] = float(np.hypot(enu[0], enu[1]))
    return hpe, valid


def hpe95(hpe: np.ndarray, mask: np.ndarray | None = None) -> float:
    h = hpe if mask is None else hpe[mask]
    h = h[np.isfinite(h)]
    return float(np.percentile(h, 95)) if h.size else float("nan")
