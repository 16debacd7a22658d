"""numpy structured dtypes of the sensor topics of a recording (DESIGN.md, recording format).

Each sensor message is a batch (about 1 s) of rows of one of these dtypes; ``t_gps_s`` is GPS
seconds since the GPS epoch (float64 keeps ~0.1 µs resolution for current dates)."""

from __future__ import annotations

import numpy as np

from replaybench.core.errors import ConfigError

__all__ = ["IMU_DTYPE", "ODOMETER_DTYPE", "VISUAL_DTYPE", "REFERENCE_DTYPE", "GNSS_TRUTH_DTYPE",
           "SENSOR_TOPICS", "ADDED_FIELDS", "conform_sensor_rows", "truth_cn0_filtered_dbhz"]

IMU_DTYPE = np.dtype([
    ("t_gps_s", "<f8"),
    ("f_x_mps2", "<f8"), ("f_y_mps2", "<f8"), ("f_z_mps2", "<f8"),  # specific force, body frame
    ("w_x_radps", "<f8"), ("w_y_radps", "<f8"), ("w_z_radps", "<f8"),  # angular rate, body frame
])

ODOMETER_DTYPE = np.dtype([("t_gps_s", "<f8"), ("speed_mps", "<f8")])

VISUAL_DTYPE = np.dtype([
    ("t_gps_s", "<f8"),
    ("dheading_rad", "<f8"),  # heading change since the previous visual epoch
    ("translation_m", "<f8"),  # distance travelled since the previous visual epoch
])

REFERENCE_DTYPE = np.dtype([
    ("t_gps_s", "<f8"),
    ("x_m", "<f8"), ("y_m", "<f8"), ("z_m", "<f8"),  # ECEF position
    ("vx_mps", "<f8"), ("vy_mps", "<f8"), ("vz_mps", "<f8"),  # ECEF velocity (NaN when unknown)
    ("roll_rad", "<f8"), ("pitch_rad", "<f8"), ("yaw_rad", "<f8"),  # body→NED attitude (NaN if unknown)
])

GNSS_TRUTH_DTYPE = np.dtype([
    ("t_gps_s", "<f8"),
    ("prn", "<i2"),
    ("range_m", "<f8"),  # geometric range + satellite clock + atmosphere, as the signal carries it
    ("doppler_hz", "<f8"),
    ("cn0_dbhz", "<f8"),  # at the antenna output, before the front-end filter
    ("cn0_filtered_dbhz", "<f8"),  # after the front-end filter, as a correlator measures it (NaN: unknown)
    ("code_phase_chips", "<f8"),
    ("carrier_phase_cycles", "<f8"),
    ("visible", "<u1"),  # 0 when blocked
])

SENSOR_TOPICS: dict[str, np.dtype] = {
    "/imu": IMU_DTYPE,
    "/odometer": ODOMETER_DTYPE,
    "/visual": VISUAL_DTYPE,
    "/reference": REFERENCE_DTYPE,
    "/gnss/truth": GNSS_TRUTH_DTYPE,
}

# Fields added to a topic's dtype after format v1 was first written, with the value that rows of
# an older recording get for them (its channel metadata holds the dtype it was written with).
ADDED_FIELDS: dict[str, dict[str, float]] = {
    "/gnss/truth": {"cn0_filtered_dbhz": float("nan")},
}


def conform_sensor_rows(topic: str, rows: np.ndarray) -> np.ndarray:
    """``rows`` in the current dtype of ``topic``: unchanged when it already has it; rows of an
    older layout (a subset of the fields, the missing ones all in ADDED_FIELDS) are copied field
    by field, the added fields filled with their ADDED_FIELDS value. Anything else is an error."""
    if topic not in SENSOR_TOPICS:
        raise ConfigError(f"unknown sensor topic {topic!r}; known: {', '.join(SENSOR_TOPICS)}")
    dtype = SENSOR_TOPICS[topic]
    if rows.dtype == dtype:
        return rows
    have = rows.dtype.names or ()
    added = ADDED_FIELDS.get(topic, {})
    missing = [n for n in dtype.names if n not in have]
    if set(have) - set(dtype.names) or any(n not in added for n in missing):
        raise ConfigError(f"rows for {topic} must have dtype {dtype.descr} (or an older layout lacking only "
                          f"{sorted(added) or 'nothing'}), got {rows.dtype.descr}")
    out = np.empty(rows.shape, dtype=dtype)
    for name in have:
        out[name] = rows[name]
    for name in missing:
        out[name] = added[name]
    return out


def truth_cn0_filtered_dbhz(rows: np.ndarray) -> np.ndarray | None:
    """The C/N0 after the front-end filter of /gnss/truth rows, or None when the recording
    predates the column (or came through a copy that filled it with NaN): then only the
    antenna value ``cn0_dbhz`` is known, which is higher by the unknown filter loss."""
    if "cn0_filtered_dbhz" not in (rows.dtype.names or ()):
        return None
    values = rows["cn0_filtered_dbhz"]
    if values.size and np.all(np.isnan(values)) and not np.all(np.isnan(rows["cn0_dbhz"])):
        return None
    return values
