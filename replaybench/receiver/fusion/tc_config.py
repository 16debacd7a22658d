"""Configuration of the tightly coupled navigators (``tc``, ``tc-ms`` and, through
``fusion.vector``, ``utc``, ``utc-ms``): process and measurement noise of the error-state EKF,
initialisation, fix validity, clock-jump detection and the multi-sensor updates, as a frozen
pydantic model validated from a mapping with errors that name the field."""

from __future__ import annotations

from collections.abc import Mapping

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from replaybench.core.errors import ConfigError
from replaybench.receiver.config import PvtConfig
from replaybench.receiver.fusion import aiding
from replaybench.receiver.fusion.error_model import ProcessNoise
from replaybench.receiver.fusion.gnss_updates import GnssMeasurementConfig

__all__ = ["TcConfig", "tc_config_from"]


class TcConfig(BaseModel):
    """Error-state EKF settings. Defaults fit the consumer-MEMS grade of ``synth.imu`` (white-noise
    densities a little above the datasheet to absorb unmodelled scale-factor errors) and a TCXO."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    filter_rate_hz: float = Field(50.0, gt=0.0, le=1000.0)  # covariance propagation rate
    gnss: GnssMeasurementConfig = GnssMeasurementConfig()
    gate_probability: float = Field(1e-4, gt=0.0, lt=1.0)  # per-row chi-square gate (false rejection)
    accel_noise_density_mps2_rthz: float = Field(8.0e-4, gt=0.0)
    gyro_noise_density_radps_rthz: float = Field(3.0e-4, gt=0.0)
    accel_bias_sigma_mps2: float = Field(1.0e-2, gt=0.0)
    accel_bias_corr_time_s: float = Field(300.0, gt=0.0)
    gyro_bias_sigma_radps: float = Field(5.0e-4, gt=0.0)
    gyro_bias_corr_time_s: float = Field(300.0, gt=0.0)
    clock_phase_psd_m2ps: float = Field(0.1, gt=0.0)
    clock_freq_psd_m2ps3: float = Field(0.1, gt=0.0)
    init_pos_sigma_m: float = Field(5.0, gt=0.0)
    init_pos_sigma_gnss_fix_m: float = Field(0.5, gt=0.0)  # ... on the receiver's (carrier-smoothed) fix
    init_vel_sigma_mps: float = Field(0.3, gt=0.0)
    init_roll_pitch_sigma_deg: float = Field(1.0, gt=0.0)
    init_heading_sigma_deg: float = Field(10.0, gt=0.0)
    init_clock_bias_sigma_m: float = Field(10.0, gt=0.0)
    init_clock_drift_sigma_mps: float = Field(1.0, gt=0.0)
    init_gal_clock_sigma_m: float = Field(300.0, gt=0.0)  # Galileo time offset unknown a priori
    heading_init_speed_mps: float = Field(0.5, gt=0.0)
    rest_speed_mps: float = Field(0.15, gt=0.0)
    initial_heading_deg: float | None = Field(None, ge=-360.0, le=360.0)  # known heading: start at once
    wls: PvtConfig = PvtConfig()  # the SPP used before the filter is initialised
    valid_sigma_h_m: float = Field(25.0, gt=0.0)  # a fix is valid while the horizontal 1σ is below
    # ... and while it is not free inertial: a GNSS update accepted within this (about one 1-Hz epoch),
    max_inertial_coast_s: float = Field(1.5, ge=0.0)
    # ... or (multi-sensor modes) an odometer / ZUPT / visual-translation update within this
    max_aiding_age_s: float = Field(2.0, ge=0.0)
    clock_jump_m: float = Field(1000.0, gt=0.0)  # a common pseudorange step above this is a clock jump
    clock_jump_spread_m: float = Field(100.0, gt=0.0)  # ... when all innovations agree within this
    use_carrier_rate: bool = True  # time-differenced carrier phase rows (fusion.carrier_rate)
    carrier_rate_sigma_mps: float = Field(0.02, gt=0.0)
    use_odometer: bool = True  # multi-sensor updates (tc-ms / utc-ms only)
    use_nhc: bool = True
    use_zero_velocity: bool = True
    use_visual: bool = True
    odometer_noise_mps: float = Field(0.05, gt=0.0)
    odometer_scale_sigma: float = Field(0.01, ge=0.0)
    nhc_rate_hz: float = Field(10.0, gt=0.0, le=1000.0)
    nhc_sigma_mps: float = Field(0.05, gt=0.0)
    zupt_sigma_mps: float = Field(0.02, gt=0.0)
    zaru_sigma_radps: float = Field(2.0e-3, gt=0.0)
    visual_heading_sigma_rad: float = Field(0.003, gt=0.0)
    visual_translation_sigma_m: float = Field(0.03, gt=0.0)

    def aiding_params(self) -> aiding.AidingParams:
        return aiding.AidingParams(
            self.use_odometer,
            self.use_nhc,
            self.use_zero_velocity,
            self.use_visual,
            self.odometer_noise_mps,
            self.odometer_scale_sigma,
            self.nhc_rate_hz,
            self.nhc_sigma_mps,
            self.zupt_sigma_mps,
            self.zaru_sigma_radps,
            self.visual_heading_sigma_rad,
            self.visual_translation_sigma_m,
        )

    def process_noise(self) -> ProcessNoise:
        return ProcessNoise(
            self.accel_noise_density_mps2_rthz,
            self.gyro_noise_density_radps_rthz,
            self.accel_bias_sigma_mps2,
            self.accel_bias_corr_time_s,
            self.gyro_bias_sigma_radps,
            self.gyro_bias_corr_time_s,
            self.clock_phase_psd_m2ps,
            self.clock_freq_psd_m2ps3,
        )


def tc_config_from(config: TcConfig | Mapping | None) -> TcConfig:
    """A TcConfig from a model, a mapping of fields (validated, errors name the field) or None."""
    if config is None:
        return TcConfig()
    if isinstance(config, TcConfig):
        return config
    if not isinstance(config, Mapping):
        raise ConfigError(f"tc configuration must be a mapping of fields, got {type(config).__name__}")
    try:
        return TcConfig.model_validate(dict(config))
    except ValidationError as exc:
        parts = [
            f"{'.'.join(str(x) for x in e['loc']) or 'tc'}: {e['msg']} (got {e.get('input')!r})"
            for e in exc.errors()
        ]
        raise ConfigError("invalid tc configuration: " + "; ".join(parts)) from None
