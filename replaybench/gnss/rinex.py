"""RINEX 2.x / 3.x navigation file parser (GPS LNAV, QZSS LNAV, Galileo).

Follows the RINEX 2.11 and 3.04 format descriptions (IGS/RTCM): header labels in columns
61-80, data records of one epoch line plus continuation lines of four D19.12 fields each
(columns 4-80 in RINEX 2, 5-80 in RINEX 3). Parsing is by fixed columns first, with a
tokenising fallback for mangled lines; 'D' exponents are accepted; trailing fields that a
writer left out read as 0.0 (never NaN). GLONASS, SBAS, BeiDou and IRNSS records are skipped
but listed in ``NavData.catalog`` (their satellite ids and epochs).
"""

from __future__ import annotations

import datetime as _dt
import gzip
import logging
import math
import re
from pathlib import Path

from replaybench.core.errors import InputFormatError, NotFoundError
from replaybench.core.gpstime import NS_PER_S, SECONDS_PER_WEEK, gps_ns_from_datetime
from replaybench.gnss.ephemeris import GalEphemeris, GpsEphemeris, UtcParams, gps_seconds_near
from replaybench.gnss.navdata import NavData

__all__ = ["NavData", "parse_nav", "read_nav", "parse_float", "read_text", "default_nav_path"]

_log = logging.getLogger(__name__)
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[DdEe][+-]?\d+)?")
_FIELD_W = 19  # D19.12 field width
_KEPLER_SYSTEMS = {"G", "E", "J"}
_MIN_KEPLER_LINES = 6  # epoch line + orbit lines through IDOT; later fields may be left out


class _Ctx:
    """Where we are in the file, for error messages."""

    __slots__ = ("source", "line_no")

    def __init__(self, source: str) -> None:
        self.source = source
        self.line_no = 0

    def error(self, what: str) -> InputFormatError:
        return InputFormatError(f"{self.source}, line {self.line_no}: {what}")


def parse_float(text: str) -> float:
    """One RINEX number: blanks inside removed, D exponent accepted, empty → 0.0."""
    s = text.strip().replace(" ", "").replace("D", "E").replace("d", "e")
    if not s:
        return 0.0
    value = float(s)
    if not math.isfinite(value):
        raise ValueError(f"non-finite value {text!r}")
    return value


def _fields_fixed(line: str, start: int, count: int) -> list[float]:
    return [parse_float(line[start + k * _FIELD_W:start + (k + 1) * _FIELD_W]) for k in range(count)]


def _fields(line: str, start: int, count: int, ctx: _Ctx) -> list[float]:
    """``count`` fields from column ``start``; fixed columns, else tokenised; missing → 0."""
    try:
        return _fields_fixed(line, start, count)
    except ValueError:
        pass
    tokens = _NUMBER.findall(line[start:])
    rest = _NUMBER.sub("", line[start:]).strip()
    if rest or len(tokens) > count:
        raise ctx.error(f"cannot read {count} numeric fields from {line.strip()!r}")
    values = [parse_float(t) for t in tokens]
    return values + [0.0] * (count - len(values))


def _header_numbers(text: str) -> list[float]:
    return [parse_float(t) for t in _NUMBER.findall(text)]


def read_text(path: Path) -> str:
    """Text of a file, transparently gunzipped when it starts with the gzip magic bytes."""
    raw = path.read_bytes()
    if raw[:2] == b"\x1f\x8b":
        try:
            raw = gzip.decompress(raw)
        except (OSError, EOFError) as exc:
            raise InputFormatError(f"{path}: corrupt gzip stream ({exc})") from exc
    return raw.decode("latin-1")


def default_nav_path() -> Path:
    """The broadcast ephemeris shipped inside the package (IGS brdc 2022-01-01, GPS week 2190),
    the runtime default of the built-in scenarios."""
    return Path(__file__).resolve().parents[1] / "data" / "brdc0010.22n"


def read_nav(path) -> NavData:
    """Read a RINEX 2/3 navigation file (plain or gzip-compressed)."""
    p = Path(path)
    if not p.is_file():
        raise NotFoundError(f"RINEX navigation file {p} does not exist")
    return parse_nav(read_text(p), source=str(p))


def parse_nav(text: str, source: str = "<text>") -> NavData:
    """Parse the text of a RINEX 2/3 navigation file."""
    ctx = _Ctx(source)
    lines = text.splitlines()
    header, body_start = _parse_header(lines, ctx)
    version = header["version"]
    records = _split_records(lines, body_start, version)
    gps, gal, qzss, catalog = [], [], [], []
    for line_no, rec_lines in records:
        ctx.line_no = line_no
        sv, t_toc_gps_s, values = _read_record(rec_lines, version, header["system"], ctx)
        catalog.append((sv, t_toc_gps_s))
        if sv[0] == "G":
            gps.append(_gps_from_values(int(sv[1:]), t_toc_gps_s, values))
        elif sv[0] == "J":
            qzss.append(_gps_from_values(int(sv[1:]), t_toc_gps_s, values))
        elif sv[0] == "E":
            gal.append(_gal_from_values(int(sv[1:]), t_toc_gps_s, values))
    _log.debug("%s: %d GPS, %d Galileo, %d QZSS records", source, len(gps), len(gal), len(qzss))
    return NavData(
        gps=gps, galileo=gal, qzss=qzss, iono_alpha=header.get("iono_alpha"),
        iono_beta=header.get("iono_beta"), iono_gal=header.get("iono_gal"),
        leap_seconds=header.get("leap_seconds"), utc=header.get("utc"),
        time_corr=header.get("time_corr", {}), version=version, catalog=tuple(catalog),
    )


# --- header -------------------------------------------------------------------------------

def _parse_header(lines: list[str], ctx: _Ctx) -> tuple[dict, int]:
    if not lines or "RINEX VERSION" not in lines[0][60:]:
        ctx.line_no = 1
        raise ctx.error("not a RINEX file: the first line must carry 'RINEX VERSION / TYPE'")
    header: dict = {"time_corr": {}}
    for i, line in enumerate(lines):
        ctx.line_no = i + 1
        label = line[60:].strip().upper()
        if label.startswith("END OF HEADER"):
            return header, i + 1
        _header_line(header, label, line[:60], ctx)
    raise ctx.error("no 'END OF HEADER' line")


def _header_line(header: dict, label: str, body: str, ctx: _Ctx) -> None:
    try:
        if label.startswith("RINEX VERSION"):
            _version_line(header, body, ctx)
        elif label.startswith("ION ALPHA"):
            header["iono_alpha"] = _four(_header_numbers(body), ctx)
        elif label.startswith("ION BETA"):
            header["iono_beta"] = _four(_header_numbers(body), ctx)
        elif label.startswith("IONOSPHERIC CORR"):
            _iono_corr_line(header, body, ctx)
        elif label.startswith("DELTA-UTC"):
            a0, a1, tot, wnt = (_header_numbers(body) + [0.0] * 4)[:4]
            header["utc"] = UtcParams(a0, a1, tot, int(wnt), header.get("leap_seconds") or 0)
        elif label.startswith("TIME SYSTEM CORR"):
            _time_corr_line(header, body)
        elif label.startswith("LEAP SECONDS"):
            _leap_line(header, body)
    except ValueError as exc:
        raise ctx.error(f"bad header line {label!r}: {exc}") from exc


def _version_line(header: dict, body: str, ctx: _Ctx) -> None:
    try:
        header["version"] = float(body[:9])
    except ValueError as exc:
        raise ctx.error(f"unreadable RINEX version {body[:9]!r}") from exc
    file_type = body[20:21].upper()
    if file_type not in {"N", "G", "H", "E", "L"}:
        raise ctx.error(f"file type {file_type!r} is not a navigation file (expected N)")
    system = body[40:41].upper().strip()
    if header["version"] < 3:
        system = {"N": "G", "G": "R", "H": "S", "E": "E", "L": "E"}[file_type]
    header["system"] = system or "G"


def _four(values: list[float], ctx: _Ctx) -> tuple[float, float, float, float]:
    if len(values) < 4:
        raise ctx.error(f"expected 4 ionospheric coefficients, found {len(values)}")
    return tuple(values[:4])


def _iono_corr_line(header: dict, body: str, ctx: _Ctx) -> None:
    kind = body[:4].strip().upper()
    values = _header_numbers(body[4:])
    if kind == "GPSA":
        header["iono_alpha"] = _four(values, ctx)
    elif kind == "GPSB":
        header["iono_beta"] = _four(values, ctx)
    elif kind == "GAL":
        header["iono_gal"] = tuple((values + [0.0] * 3)[:3])


def _time_corr_line(header: dict, body: str) -> None:
    kind = body[:4].strip().upper()
    a0, a1, tot, wnt = (_header_numbers(body[4:]) + [0.0] * 4)[:4]
    header["time_corr"][kind] = (a0, a1, int(tot), int(wnt))
    if kind == "GPUT":
        header["utc"] = UtcParams(a0, a1, tot, int(wnt), header.get("leap_seconds") or 0)


def _leap_line(header: dict, body: str) -> None:
    values = [int(v) for v in _header_numbers(body[:24])]
    if not values:
        return
    header["leap_seconds"] = values[0]
    utc = header.get("utc")
    if utc is not None:
        header["utc"] = UtcParams(utc.a0_s, utc.a1_sps, utc.tot_s, utc.wnt, values[0])


# --- records ------------------------------------------------------------------------------

def _split_records(lines: list[str], start: int, version: float) -> list[tuple[int, list[str]]]:
    """Group body lines into records: a record begins where the satellite field is not blank."""
    head_cols = 1 if version >= 3 else 2
    records: list[tuple[int, list[str]]] = []
    for i in range(start, len(lines)):
        line = lines[i].rstrip("\r\n")
        if not line.strip():
            continue
        if line[:head_cols].strip():
            records.append((i + 1, [line]))
        elif records:
            records[-1][1].append(line)
    return records


def _epoch_seconds(parts: list[str], ctx: _Ctx) -> float:
    """Absolute GPS seconds of an epoch 'yyyy mm dd hh mm ss' (2-digit years: 80-99 → 19xx)."""
    try:
        year, month, day, hour, minute = (int(float(p)) for p in parts[:5])
        sec = float(parts[5])
    except (ValueError, IndexError) as exc:
        raise ctx.error(f"unreadable epoch {' '.join(parts)!r}") from exc
    if year < 100:
        year += 2000 if year < 80 else 1900
    try:
        t = _dt.datetime(year, month, day, hour, minute) + _dt.timedelta(seconds=sec)
    except ValueError as exc:
        raise ctx.error(f"invalid epoch {' '.join(parts)!r}: {exc}") from exc
    return gps_ns_from_datetime(t) / NS_PER_S


def _read_record(rec: list[str], version: float, file_system: str, ctx: _Ctx):
    """(sv 'G01', t_toc_gps_s, values) of one record; values are the 3 + 4·k data fields."""
    first = rec[0]
    if version >= 3:
        sv = first[0].upper() + first[1:3].replace(" ", "0")
        epoch_parts, data_col, cont_col = first[3:23].split(), 23, 4
    else:
        sv = f"{file_system}{int(first[:2]):02d}" if first[:2].strip().isdigit() else "?"
        if sv == "?":
            raise ctx.error(f"record does not start with a satellite number: {first.strip()!r}")
        epoch_parts, data_col, cont_col = first[2:22].split(), 22, 3
    if not sv[1:].isdigit():
        raise ctx.error(f"bad satellite id {sv!r}")
    t_toc_gps_s = _epoch_seconds(epoch_parts, ctx)
    if sv[0] not in _KEPLER_SYSTEMS:
        return sv, t_toc_gps_s, []
    if len(rec) < _MIN_KEPLER_LINES:
        raise ctx.error(f"{sv} record has {len(rec)} lines; the orbit needs at least {_MIN_KEPLER_LINES}"
                        " (file truncated?)")
    values = _fields(first, data_col, 3, ctx)
    for line in rec[1:8]:
        ctx.line_no += 1
        values += _fields(line, cont_col, 4, ctx)
    return sv, t_toc_gps_s, values + [0.0] * (31 - len(values))


def _full_week(week_field: float, t_ref_gps_s: float) -> int:
    """Resolve a possibly modulo-1024 week against the epoch of the record."""
    week = int(round(week_field))
    ref_week = int(t_ref_gps_s // SECONDS_PER_WEEK)
    if abs(week - ref_week) > 1:
        week += 1024 * round((ref_week - week) / 1024)
    return week


# RINEX 3.04 broadcast-orbit fields shared by GPS LNAV (Table A4) and Galileo (Table A8): clock
# (v[0:3]), orbit (v[4:20] but v[11] = toe), week v[21]; v[3], v[20] and v[22:] differ per system.
_ORBIT_FIELDS = {4: "crs_m", 5: "delta_n_radps", 6: "m0_rad", 7: "cuc_rad", 8: "e", 9: "cus_rad",
                 10: "sqrt_a_sqrtm", 12: "cic_rad", 13: "omega0_rad", 14: "cis_rad", 15: "i0_rad",
                 16: "crc_m", 17: "omega_rad", 18: "omega_dot_radps", 19: "idot_radps"}


def _common_fields(prn: int, t_toc_gps_s: float, v: list[float]) -> dict:
    week = _full_week(v[21], t_toc_gps_s)
    toe = v[11]
    t_toe = gps_seconds_near(week, toe, t_toc_gps_s)
    fields = {name: v[i] for i, name in _ORBIT_FIELDS.items()}
    return dict(fields, prn=prn, toc_s=t_toc_gps_s % SECONDS_PER_WEEK, af0_s=v[0], af1_sps=v[1],
                af2_sps2=v[2], toe_s=toe, week=int(t_toe // SECONDS_PER_WEEK), health=int(v[24]),
                tow_tx_s=v[27], t_toe_gps_s=t_toe, t_toc_gps_s=t_toc_gps_s)


def _gps_from_values(prn: int, t_toc_gps_s: float, v: list[float]) -> GpsEphemeris:
    """Map the 29 RINEX LNAV fields (RINEX 3.04 Table A4) onto a GpsEphemeris."""
    return GpsEphemeris(**_common_fields(prn, t_toc_gps_s, v), iode=int(v[3]), l2_codes=int(v[20]),
                        l2p_flag=int(v[22]), ura_m=v[23], tgd_s=v[25], iodc=int(v[26]),
                        fit_interval_h=v[28])


def _gal_from_values(prn: int, t_toc_gps_s: float, v: list[float]) -> GalEphemeris:
    """Map the RINEX 3 Galileo fields (RINEX 3.04 Table A8) onto a GalEphemeris."""
    return GalEphemeris(**_common_fields(prn, t_toc_gps_s, v), iodnav=int(v[3]), data_sources=int(v[20]),
                        sisa_m=v[23], bgd_e5a_e1_s=v[25], bgd_e5b_e1_s=v[26])
