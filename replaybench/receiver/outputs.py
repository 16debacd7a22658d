"""Receiver outputs as text: fixes CSV, NMEA 0183 GGA/RMC, RINEX 3.04 observation file, and
the JSON payloads of the result MCAP topics. Writers take an open text stream, so the caller
(pipeline) decides where files go; nothing here touches MCAP.

NMEA 0183 v4.10 §GGA/§RMC: UTC time hhmmss.ss, latitude ddmm.mmmm, checksum = XOR of the bytes
between '$' and '*', two hex digits. RINEX 3.04 (IGS/RTCM, 2018) §5.1 header, §5.2 epoch records
``> yyyy mm dd hh mm ss.sssssss  0 nn``, observation fields F14.3 + LLI + SSI."""

from __future__ import annotations

import math
from functools import lru_cache
from typing import TextIO

import numpy as np

from replaybench.core.frames import ecef_to_geodetic
from replaybench.core.gpstime import NS_PER_S, datetime_from_gps_ns, gps_ns_to_utc
from replaybench.core.records import Fix, Observation

__all__ = [
    "FIX_CSV_COLUMNS",
    "FixCsvWriter",
    "nmea_checksum",
    "nmea_gga",
    "nmea_rmc",
    "RinexObsWriter",
    "fix_record",
    "observation_records",
    "location_fix_record",
    "LOCATION_FIX_SCHEMA",
]

FIX_CSV_COLUMNS = (
    "t_gps_s",
    "lat_deg",
    "lon_deg",
    "h_m",
    "vx_mps",
    "vy_mps",
    "vz_mps",
    "n_sats",
    "valid",
    "x_m",
    "y_m",
    "z_m",
    "clock_bias_m",
    "clock_drift_mps",
    "pdop",
    "hdop",
    "vdop",
    "prns",
)


def _geodetic(fix: Fix) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in fix.ecef_m)
    return _geodetic_xyz(x, y, z)


@lru_cache(maxsize=16)
def _geodetic_xyz(x: float, y: float, z: float) -> tuple[float, float, float]:
    """Geodetic coordinates of one position; cached because one fix feeds up to five writers
    (CSV, GGA, RMC, the result record and the Foxglove LocationFix) in the same epoch."""
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        return math.nan, math.nan, math.nan
    lat, lon, h = ecef_to_geodetic(np.array([x, y, z]))
    return float(lat), float(lon), float(h)


class FixCsvWriter:
    """Fixes CSV with a header row (FIX_CSV_COLUMNS); t_gps_s is seconds since the GPS epoch."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        stream.write(",".join(FIX_CSV_COLUMNS) + "\n")

    def write(self, fix: Fix) -> None:
        lat, lon, h = _geodetic(fix)
        v = fix.vel_ecef_mps
        vals = [
            f"{fix.t_gps_s:.6f}",
            f"{lat:.9f}",
            f"{lon:.9f}",
            f"{h:.4f}",
            f"{v[0]:.4f}",
            f"{v[1]:.4f}",
            f"{v[2]:.4f}",
            str(fix.n_sats),
            str(int(fix.valid)),
            f"{fix.ecef_m[0]:.4f}",
            f"{fix.ecef_m[1]:.4f}",
            f"{fix.ecef_m[2]:.4f}",
            f"{fix.clock_bias_m:.4f}",
            f"{fix.clock_drift_mps:.4f}",
            f"{fix.pdop:.3f}",
            f"{fix.hdop:.3f}",
            f"{fix.vdop:.3f}",
            " ".join(str(p) for p in fix.prns),
        ]
        self.stream.write(",".join(vals) + "\n")


def nmea_checksum(body: str) -> str:
    """Two hex digits: XOR of the characters between '$' and '*'."""
    c = 0
    for ch in body:
        c ^= ord(ch)
    return f"{c:02X}"


def _sentence(body: str) -> str:
    return f"${body}*{nmea_checksum(body)}\r\n"


def _nmea_lat_lon(lat: float, lon: float) -> tuple[str, str, str, str]:
    la, lo = abs(lat), abs(lon)
    lat_s = f"{int(la):02d}{(la - int(la)) * 60:07.4f}"
    lon_s = f"{int(lo):03d}{(lo - int(lo)) * 60:07.4f}"
    return lat_s, "N" if lat >= 0 else "S", lon_s, "E" if lon >= 0 else "W"


def _utc(fix: Fix):
    return gps_ns_to_utc(round(fix.t_gps_s * NS_PER_S))


def nmea_gga(fix: Fix) -> str:
    """$GPGGA sentence (quality 1 for a valid GPS fix, 0 otherwise)."""
    t = _utc(fix)
    hms = f"{t:%H%M%S}.{t.microsecond // 10000:02d}"
    if not fix.valid:
        return _sentence(f"GPGGA,{hms},,,,,0,{fix.n_sats:02d},,,M,,M,,")
    lat, lon, h = _geodetic(fix)
    la, ns, lo, ew = _nmea_lat_lon(lat, lon)
    hdop = f"{fix.hdop:.1f}" if np.isfinite(fix.hdop) else ""
    # height above the ellipsoid as altitude, geoid separation 0 (no geoid model)
    return _sentence(f"GPGGA,{hms},{la},{ns},{lo},{ew},1,{fix.n_sats:02d},{hdop},{h:.2f},M,0.0,M,,")


def nmea_rmc(fix: Fix) -> str:
    """$GPRMC sentence; speed over ground [knots] and course [deg] from the ENU velocity."""
    t = _utc(fix)
    hms = f"{t:%H%M%S}.{t.microsecond // 10000:02d}"
    date = f"{t:%d%m%y}"
    if not fix.valid:
        return _sentence(f"GPRMC,{hms},V,,,,,,,{date},,,N")
    lat, lon, _ = _geodetic(fix)
    la, ns, lo, ew = _nmea_lat_lon(lat, lon)
    from replaybench.core.frames import rot_ecef_to_enu  # noqa: PLC0415 - only needed here

    enu = rot_ecef_to_enu(lat, lon) @ fix.vel_ecef_mps
    speed_kn = float(np.hypot(enu[0], enu[1])) / 0.514444
    course = float(np.degrees(np.arctan2(enu[0], enu[1])) % 360.0)
    return _sentence(f"GPRMC,{hms},A,{la},{ns},{lo},{ew},{speed_kn:.2f},{course:.1f},{date},,,A")


class RinexObsWriter:
    """RINEX 3.04 GPS observation file: C1C L1C D1C S1C per satellite and epoch.

    The header is written on the first epoch (its time goes into TIME OF FIRST OBS); the approximate
    position is the first valid fix if given to ``write_header`` ahead, else zeros."""

    TYPES = ("C1C", "L1C", "D1C", "S1C")

    def __init__(self, stream: TextIO, marker: str = "REPLAYBENCH", approx_ecef_m=None) -> None:
        self.stream = stream
        self.marker = marker
        self.approx = approx_ecef_m
        self.header_done = False

    @staticmethod
    def _line(body: str, label: str) -> str:
        return f"{body:<60.60}{label:<20}\n"

    def _header(self, t_gps_s: float) -> None:
        t = datetime_from_gps_ns(round(t_gps_s * NS_PER_S))
        ax = self.approx if self.approx is not None else (0.0, 0.0, 0.0)
        types = "".join(f" {x}" for x in self.TYPES)
        lines = [
            self._line(f"{'3.04':>9}{'':11}{'OBSERVATION DATA':<20}{'G: GPS':<20}", "RINEX VERSION / TYPE"),
            self._line(f"{'replaybench':<20}{'':<20}{'':<20}", "PGM / RUN BY / DATE"),
            self._line(self.marker, "MARKER NAME"),
            self._line(f"{'':<20}{'':<40}", "OBSERVER / AGENCY"),
            self._line(f"{'0':<20}{'replaybench scalar':<20}{'0.1':<20}", "REC # / TYPE / VERS"),
            self._line(f"{'0':<20}{'UNKNOWN':<20}", "ANT # / TYPE"),
            self._line(f"{ax[0]:14.4f}{ax[1]:14.4f}{ax[2]:14.4f}", "APPROX POSITION XYZ"),
            self._line(f"{0.0:14.4f}{0.0:14.4f}{0.0:14.4f}", "ANTENNA: DELTA H/E/N"),
            self._line(f"G{len(self.TYPES):5d}{types}", "SYS / # / OBS TYPES"),
            self._line(
                f"{t.year:6d}{t.month:6d}{t.day:6d}{t.hour:6d}{t.minute:6d}"
                f"{t.second + t.microsecond * 1e-6:13.7f}     GPS",
                "TIME OF FIRST OBS",
            ),
            self._line("", "END OF HEADER"),
        ]
        self.stream.write("".join(lines))
        self.header_done = True

    @staticmethod
    def _field(v: float, lli: str = " ") -> str:
        if not np.isfinite(v) or abs(v) >= 1e10:
            return " " * 16
        return f"{v:14.3f}{lli} "

    def write_epoch(self, t_gps_s: float, observations: list[Observation]) -> None:
        obs = [o for o in observations if np.isfinite(o.pseudorange_m)]
        if not obs:
            return
        if not self.header_done:
            self._header(t_gps_s)
        t = datetime_from_gps_ns(round(t_gps_s * NS_PER_S))
        sec = t.second + t.microsecond * 1e-6
        out = [
            f"> {t.year:4d} {t.month:02d} {t.day:02d} {t.hour:02d} {t.minute:02d}{sec:11.7f}"
            f"  0{len(obs):3d}\n"
        ]
        for o in sorted(obs, key=lambda o: o.prn):
            out.append(
                f"G{o.prn:02d}"
                + self._field(o.pseudorange_m)
                + self._field(o.carrier_phase_cycles)
                + self._field(o.doppler_hz)
                + self._field(o.cn0_dbhz)
                + "\n"
            )
        self.stream.write("".join(out))


# --------------------------------------------------------------------------- MCAP JSON payloads
LOCATION_FIX_SCHEMA = {
    "title": "foxglove.LocationFix",
    "type": "object",
    "properties": {
        "timestamp": {
            "type": "object",
            "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}},
        },
        "frame_id": {"type": "string"},
        "latitude": {"type": "number"},
        "longitude": {"type": "number"},
        "altitude": {"type": "number"},
        "position_covariance": {"type": "array", "items": {"type": "number"}},
        "position_covariance_type": {"type": "integer"},
    },
}


def _num(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None


def fix_record(fix: Fix, reason: str = "") -> dict:
    """JSON payload of /rx/fix."""
    lat, lon, h = _geodetic(fix)
    return {
        "t_gps_s": fix.t_gps_s,
        "valid": fix.valid,
        "reason": reason,
        "lat_deg": _num(lat),
        "lon_deg": _num(lon),
        "h_m": _num(h),
        "ecef_m": [_num(v) for v in fix.ecef_m],
        "vel_ecef_mps": [_num(v) for v in fix.vel_ecef_mps],
        "clock_bias_m": _num(fix.clock_bias_m),
        "clock_drift_mps": _num(fix.clock_drift_mps),
        "n_sats": fix.n_sats,
        "pdop": _num(fix.pdop),
        "hdop": _num(fix.hdop),
        "vdop": _num(fix.vdop),
        "prns": list(fix.prns),
    }


def observation_records(t_gps_s: float, observations: list[Observation]) -> dict:
    """JSON payload of /rx/observables (one message per epoch)."""
    return {
        "t_gps_s": t_gps_s,
        "observations": [
            {
                "prn": o.prn,
                "t_rx_s": o.t_gps_s,
                "pseudorange_m": _num(o.pseudorange_m),
                "doppler_hz": _num(o.doppler_hz),
                "carrier_phase_cycles": _num(o.carrier_phase_cycles),
                "cn0_dbhz": _num(o.cn0_dbhz),
                "lock_time_s": _num(o.lock_time_s),
            }
            for o in observations
        ],
    }


def location_fix_record(fix: Fix, frame_id: str = "receiver") -> dict | None:
    """foxglove.LocationFix payload, or None for an invalid fix."""
    if not fix.valid:
        return None
    lat, lon, h = _geodetic(fix)
    ns = round(fix.t_gps_s * NS_PER_S)
    var = (fix.hdop * 2.0) ** 2 if np.isfinite(fix.hdop) else 0.0
    return {
        "timestamp": {"sec": ns // NS_PER_S, "nsec": ns % NS_PER_S},
        "frame_id": frame_id,
        "latitude": lat,
        "longitude": lon,
        "altitude": h,
        "position_covariance": [var, 0, 0, 0, var, 0, 0, 0, 4 * var],
        "position_covariance_type": 1,
    }
