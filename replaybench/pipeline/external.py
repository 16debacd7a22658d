"""External device under test: the GNSS-SDR receiver (Debian package ``gnss-sdr``) as receiver
mode ``gnss-sdr``, scored exactly like the built-in modes.

The (impaired) recording is exported to a flat file with a generated configuration
(``store.export_iq_file(..., gnss_sdr_conf=True)``), the fields of the run's receiver configuration
that describe the experiment rather than the receiver design are carried over (channel count,
Doppler search range, output rate, elevation mask, ionosphere/troposphere models), raw GNSS-SDR
keys can be added under ``receiver.gnss_sdr.overrides``, the binary runs with its log captured, and
its NMEA output (GGA/RMC fixes, GSA DOPs, GSV C/N0 and sky position per satellite) becomes a result
MCAP with the same topics as the built-in modes (``pipeline.result_writer``).

Files kept next to the result MCAP in ``gnss-sdr/``: ``gnss-sdr.conf``, ``gnss-sdr.log`` (stdout
and stderr) and ``gnss-sdr.nmea``. The exported flat file is deleted at the end."""

from __future__ import annotations

import logging
import re
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from replaybench.core.errors import ConfigError, ExternalToolError, NotFoundError
from replaybench.core.gpstime import NS_PER_S, gps_ns_to_utc
from replaybench.core.records import Fix
from replaybench.core.validation import describe_validation_error
from replaybench.pipeline.result_writer import ResultWriter
from replaybench.receiver.config import ReceiverConfig
from replaybench.receiver.outputs import fix_record, location_fix_record
from replaybench.scoring.fixfile import read_fixes_nmea
from replaybench.scoring.series import FixSeries
from replaybench.store import export_iq_file, open_recording
from replaybench.store.gnss_sdr_conf import GNSS_SDR_ITEM_TYPES

__all__ = ["GnssSdrOptions", "gnss_sdr_options", "configure", "run_gnss_sdr", "nmea_epochs", "NmeaEpoch",
           "OBSERVABLE_INTERVAL_MS"]

_LOG = logging.getLogger(__name__)
OBSERVABLE_INTERVAL_MS = 20  # GNSS-SDR's default observables period; PVT output must be a multiple [ms]
_KEY_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*\.[A-Za-z0-9_.]+$")
_FAILURE_MARKS = ("Unable to connect flowgraph", "exiting the program", "Unable to open")
_TIME_RE = re.compile(r"Current receiver time: (\d+)")
LOG_TAIL_LINES = 25


class GnssSdrOptions(BaseModel):
    """``receiver.gnss_sdr`` of a scenario: how to run the binary (not the receiver design)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    executable: str = "gnss-sdr"  # name on PATH or an absolute path
    timeout_s: float = Field(1800.0, gt=0.0)  # wall-clock limit of one gnss-sdr run [s]
    # raw GNSS-SDR configuration keys, applied last (e.g. {"Tracking_1C.dll_bw_hz": 1.0})
    overrides: dict[str, str | int | float | bool] = Field(default_factory=dict)


def gnss_sdr_options(data: dict | None) -> GnssSdrOptions:
    """Validate ``receiver.gnss_sdr`` (errors name the field)."""
    try:
        opts = GnssSdrOptions.model_validate(dict(data or {}))
    except ValidationError as exc:
        raise ConfigError(describe_validation_error(exc, "receiver.gnss_sdr", limit=1)) from None
    for key in opts.overrides:
        if not _KEY_RE.match(key):
            raise ConfigError(f"receiver.gnss_sdr.overrides: {key!r} is not a GNSS-SDR key (Block.parameter)")
    return opts


def _set_key(text: str, key: str, value) -> str:
    """Set ``key=value`` in a GNSS-SDR configuration (replace the line, or append it)."""
    if isinstance(value, bool):
        value = "true" if value else "false"
    line = f"{key}={value}"
    pattern = re.compile(rf"^{re.escape(key)}=.*$", re.MULTILINE)
    if pattern.search(text):
        return pattern.sub(lambda _m: line, text, count=1)
    return text.rstrip("\n") + "\n" + line + "\n"


def _output_rate_ms(rate_hz: float) -> int:
    ms = 1000.0 / rate_hz
    if abs(ms - round(ms)) > 1e-9 or round(ms) % OBSERVABLE_INTERVAL_MS:
        raise ConfigError(f"receiver.pvt.rate_hz={rate_hz:g}: GNSS-SDR needs an output period that is a "
                          f"multiple of {OBSERVABLE_INTERVAL_MS} ms (e.g. 1, 2, 5, 10, 25, 50 Hz)")
    return int(round(ms))


def configure(base_text: str, cfg: ReceiverConfig, opts: GnssSdrOptions, *, n_samples: int,
              output_dir: Path) -> str:
    """The exporter's configuration with the run's experiment settings and the user's overrides.

    ``n_samples`` = 0 processes the whole file."""
    if cfg.start != "cold":
        raise ConfigError(f"receiver.start={cfg.start}: mode gnss-sdr always makes a cold start from the "
                          "exported file; use start: cold")
    rate_ms = _output_rate_ms(cfg.pvt.rate_hz)
    settings = {
        "SignalSource.samples": int(n_samples),
        "Channels_1C.count": cfg.n_channels,
        "Acquisition_1C.doppler_max": int(round(cfg.acquisition.doppler_max_hz)),
        "PVT.output_rate_ms": rate_ms,
        "PVT.display_rate_ms": rate_ms,
        "PVT.elevation_mask": f"{cfg.pvt.elevation_mask_deg:g}",
        "PVT.iono_model": "Broadcast" if cfg.pvt.iono_model == "klobuchar" else "OFF",
        "PVT.trop_model": "Saastamoinen" if cfg.pvt.trop_model == "saastamoinen" else "OFF",
        "PVT.output_path": str(output_dir),
        "PVT.nmea_dump_filename": "gnss-sdr.nmea",
        "PVT.flag_nmea_tty_port": False,
        "PVT.flag_rtcm_server": False,
        "PVT.flag_rtcm_tty_port": False,
    }
    text = base_text
    for key, value in {**settings, **opts.overrides}.items():
        text = _set_key(text, key, value)
    return text


# ----------------------------------------------------------------------------------- NMEA extras
@dataclass(slots=True)
class NmeaEpoch:
    """What one NMEA epoch says besides the position: GGA satellite count, GSA PRNs and DOPs,
    GSV per-satellite (prn, elevation [deg], azimuth [deg], C/N0 [dB-Hz])."""

    n_sats: int = 0
    prns: tuple[int, ...] = ()
    pdop: float = float("nan")
    hdop: float = float("nan")
    vdop: float = float("nan")
    sats: list[tuple[int, float, float, float]] = field(default_factory=list)


def _num(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return float("nan")


def _gsv_sats(f: list[str]) -> list[tuple[int, float, float, float]]:
    """NMEA 0183 v4.10 §GSV: groups of 4 fields (PRN, elevation, azimuth, SNR) after field 3."""
    out = []
    n_groups = (len(f) - 4) // 4
    for k in range(n_groups):
        prn, el, az, snr = f[4 + 4 * k: 8 + 4 * k]
        if prn.strip().isdigit():
            out.append((int(prn), _num(el), _num(az), _num(snr)))
    return out


def nmea_epochs(text: str) -> dict[float, NmeaEpoch]:
    """UTC time of day [s] → :class:`NmeaEpoch`; GSA/GSV belong to the last GGA/RMC time seen."""
    out: dict[float, NmeaEpoch] = {}
    tod = None
    for raw in text.splitlines():
        line = raw.strip()
        if not line.startswith("$"):
            continue
        f = line.split("*")[0].split(",")
        kind = f[0][3:]
        if kind in ("GGA", "RMC") and len(f) > 1 and len(f[1]) >= 6:
            tod = round(int(f[1][:2]) * 3600 + int(f[1][2:4]) * 60 + float(f[1][4:]), 2)
            ep = out.setdefault(tod, NmeaEpoch())
            if kind == "GGA" and len(f) > 7 and f[7].strip().isdigit():
                ep.n_sats = int(f[7])
        elif tod is None:
            continue
        elif kind == "GSA" and len(f) >= 18:
            ep = out[tod]
            ep.prns = tuple(int(p) for p in f[3:15] if p.strip().isdigit())
            ep.pdop, ep.hdop, ep.vdop = _num(f[15]), _num(f[16]), _num(f[17])
        elif kind == "GSV":
            out[tod].sats.extend(_gsv_sats(f))
    return out


def _utc_tod_s(t_gps_s: float) -> float:
    u = gps_ns_to_utc(round(t_gps_s * NS_PER_S))
    return round(u.hour * 3600 + u.minute * 60 + u.second + u.microsecond * 1e-6, 2)


# ----------------------------------------------------------------------------------- running
def _executable(opts: GnssSdrOptions) -> str:
    exe = shutil.which(opts.executable)
    if exe is None:
        raise ExternalToolError(f"receiver mode gnss-sdr needs the {opts.executable!r} binary, which is not "
                                "installed or not on PATH (Debian/Ubuntu: apt-get install gnss-sdr)")
    return exe


def _version(exe: str) -> str:
    try:
        proc = subprocess.run([exe, "--version"], capture_output=True, text=True, timeout=30,
                              stdin=subprocess.DEVNULL, check=False)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    m = re.search(r"version\s+(\S+)", proc.stdout + proc.stderr)
    return m.group(1) if m else "unknown"


def _tail(path: Path, n: int = LOG_TAIL_LINES) -> str:
    try:
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError:
        return "(no log)"
    return "\n".join(lines[-n:])


def _run_binary(exe: str, conf: Path, work: Path, log_path: Path, timeout_s: float,
                progress: Callable[[float], None] | None) -> None:
    """Run gnss-sdr, stream its output to ``log_path`` and report receiver seconds to ``progress``."""
    cmd = [exe, f"--config_file={conf}", f"--log_dir={work}"]
    t_end = time.monotonic() + timeout_s
    done_s = 0
    with open(log_path, "w", encoding="utf-8") as log, subprocess.Popen(
            cmd, cwd=work, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
            text=True, errors="replace", bufsize=1) as proc:
        try:
            for line in proc.stdout:
                log.write(line)
                m = _TIME_RE.search(line)
                if m and progress is not None and int(m.group(1)) > done_s:
                    progress(float(int(m.group(1)) - done_s))
                    done_s = int(m.group(1))
                if time.monotonic() > t_end:
                    raise ExternalToolError(f"gnss-sdr did not finish within {timeout_s:g} s; log tail:\n"
                                            f"{_tail(log_path)}")
            rc = proc.wait()
        except BaseException:
            proc.kill()
            proc.wait()
            raise
    text = log_path.read_text(encoding="utf-8", errors="replace")
    if rc != 0 or any(mark in text for mark in _FAILURE_MARKS):
        raise ExternalToolError(f"gnss-sdr failed (exit code {rc}); log tail:\n{_tail(log_path)}")


def _export_format(sample_format: str, is_complex: bool) -> str:
    if sample_format in GNSS_SDR_ITEM_TYPES:
        return sample_format
    return "ci8" if sample_format == "cpacked2" else ("cf32" if is_complex else "i16")


def _export(recording: Path, work: Path, band: str) -> tuple[str, dict]:
    """Flat file + configuration in ``work``; returns (configuration text, recording facts)."""
    from replaybench.core.sampleformat import get_format

    with open_recording(recording) as rec:
        if band not in rec.bands:
            raise NotFoundError(f"{recording} has no band {band!r} (bands: {', '.join(rec.bands)})")
        info = rec.bands[band]
        facts = {"start_gps_ns": rec.start_gps_ns, "duration_s": rec.duration_s(band),
                 "sample_rate_hz": info.sample_rate_hz, "sample_format": info.sample_format}
    fmt = _export_format(info.sample_format, get_format(info.sample_format).is_complex)
    files = export_iq_file(recording, work / "signal.dat", band=band, sample_format=fmt, gnss_sdr_conf=True)
    return files["gnss_sdr_conf"].read_text(encoding="utf-8"), facts


def _fixes(nmea_path: Path, start_gps_ns: int) -> FixSeries:
    if not nmea_path.exists():
        return FixSeries.from_arrays(np.zeros(0), np.zeros((0, 3)))
    text = nmea_path.read_text(encoding="ascii", errors="replace")
    if "GGA," not in text:
        return FixSeries.from_arrays(np.zeros(0), np.zeros((0, 3)))
    return read_fixes_nmea(text, str(nmea_path), date_gps_ns=start_gps_ns)


def _write_result(out: Path, fixes: FixSeries, extras: dict[float, NmeaEpoch], metadata: dict) -> int:
    """The result MCAP in the built-in modes' topics; returns the number of valid fixes."""
    writer = ResultWriter(out)
    n_valid = 0
    try:
        for k in range(len(fixes)):
            t = float(fixes.t_gps_s[k])
            ep = extras.get(_utc_tod_s(t), NmeaEpoch())
            fix = Fix(t_gps_s=t, ecef_m=fixes.ecef_m[k], vel_ecef_mps=fixes.vel_ecef_mps[k],
                      clock_bias_m=float("nan"), clock_drift_mps=float("nan"), n_sats=ep.n_sats,
                      valid=bool(fixes.valid[k]), pdop=ep.pdop, hdop=ep.hdop, vdop=ep.vdop, prns=ep.prns)
            n_valid += int(fix.valid)
            writer.put("/rx/fix", t, fix_record(fix, "" if fix.valid else "no fix (GGA quality 0)"))
            channels = [{"prn": p, "mode": "tracking", "cn0_dbhz": c, "doppler_hz": None,
                         "elevation_deg": el, "azimuth_deg": az} for p, el, az, c in ep.sats]
            writer.put("/rx/channels", t, {"t_gps_s": t, "channels": channels})
            writer.put("/rx/observables", t, {"t_gps_s": t, "observations": []})
            loc = location_fix_record(fix)
            if loc is not None:
                writer.put("/rx/location", t, loc)
        writer.close(metadata)
    except BaseException:
        writer.abort()
        raise
    return n_valid


def run_gnss_sdr(recording, out, *, cfg: ReceiverConfig | None = None, options: GnssSdrOptions | None = None,
                 band: str = "L1", duration_s: float | None = None,
                 progress: Callable[[float], None] | None = None) -> dict:
    """Replay ``recording`` through GNSS-SDR and write the result MCAP ``out``; returns the summary.

    ``progress`` is called with the receiver seconds processed since the last call."""
    cfg = cfg or ReceiverConfig()
    opts = options or GnssSdrOptions()
    exe = _executable(opts)
    out = Path(out)
    recording = Path(recording)
    side = out.parent / "gnss-sdr"
    side.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".gnss-sdr-", dir=out.parent) as tmp:
        work = Path(tmp)
        base, facts = _export(recording, work, band)
        n_samples = 0 if duration_s is None else int(round(duration_s * facts["sample_rate_hz"]))
        text = configure(base, cfg, opts, n_samples=n_samples, output_dir=work)
        conf = work / "gnss-sdr.conf"
        conf.write_text(text, encoding="utf-8")
        (side / "gnss-sdr.conf").write_text(text, encoding="utf-8")
        log_path = side / "gnss-sdr.log"
        t0 = time.perf_counter()
        _run_binary(exe, conf, work, log_path, opts.timeout_s, progress)
        wall_s = time.perf_counter() - t0
        nmea = work / "gnss-sdr.nmea"
        if nmea.exists():
            shutil.copyfile(nmea, side / "gnss-sdr.nmea")
        fixes = _fixes(nmea, facts["start_gps_ns"])
        extras = nmea_epochs(nmea.read_text(encoding="ascii", errors="replace")) if nmea.exists() else {}
    t_valid = fixes.t_gps_s[fixes.valid]
    summary = {
        "mode": "gnss-sdr", "recording": str(recording), "start": "cold",
        "sample_rate_hz": facts["sample_rate_hz"], "sample_format": facts["sample_format"],
        "gnss_sdr_version": _version(exe), "gnss_sdr_wall_s": round(wall_s, 3),
        "epochs": len(fixes),
        "valid_fixes": int(t_valid.size),
        "ttff_s": float(t_valid[0] - facts["start_gps_ns"] / NS_PER_S) if t_valid.size else None,
        "tracked_prns": sorted({s[0] for ep in extras.values() for s in ep.sats}),
        "processed_s": duration_s if duration_s is not None else facts["duration_s"],
        # beside the result MCAP (relative: the run directory is renamed into place at the end)
        "files": {"config": "gnss-sdr/gnss-sdr.conf", "log": "gnss-sdr/gnss-sdr.log",
                  "nmea": "gnss-sdr/gnss-sdr.nmea" if (side / "gnss-sdr.nmea").exists() else None},
    }
    meta = {"summary": summary, "config": cfg.model_dump(mode="json"), "gnss_sdr_config": text}
    _write_result(out, fixes, extras, meta)
    if not t_valid.size:
        _LOG.warning("gnss-sdr produced no fix on %s (log: %s)", recording, log_path)
    return summary
