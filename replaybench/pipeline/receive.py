"""Replay one recording through a receiver and write the results: the glue between the store
(recording reader) and the receiver package (which never imports the store).

Result MCAP (profile ``replaybench-result``), JSON messages, ``log_time`` = GPS time [ns] of the epoch:
- ``/rx/fix``: one per output epoch (``receiver.outputs.fix_record``: t_gps_s, valid, reason, lat/lon/h,
  ECEF position/velocity, clock, DOPs, PRNs used);
- ``/rx/channels``: one per epoch, ``{"t_gps_s", "channels": [ChannelStatus fields]}``;
- ``/rx/observables``: one per epoch (``receiver.outputs.observation_records``);
- ``/rx/location``: ``foxglove.LocationFix`` (JSON schema) for valid fixes, viewable in Foxglove;
- metadata ``replaybench.result``: recording, mode, configuration and the run summary."""

from __future__ import annotations

import contextlib
import dataclasses
import logging
from collections.abc import Callable
from pathlib import Path

import numpy as np

from replaybench.core.errors import ConfigError, InputFormatError, NotFoundError
from replaybench.gnss.rinex import parse_nav
from replaybench.pipeline.result_writer import RESULT_TOPICS, ResultWriter
from replaybench.pipeline.results import read_result_topic
from replaybench.receiver.config import ReceiverConfig
from replaybench.receiver.outputs import (
    FixCsvWriter,
    RinexObsWriter,
    fix_record,
    location_fix_record,
    nmea_gga,
    nmea_rmc,
    observation_records,
)
from replaybench.receiver.registry import make_receiver
from replaybench.receiver.scalar import ChannelStatus
from replaybench.store import RecordingReader, open_recording

__all__ = ["receive", "read_result_fix_records", "RESULT_TOPICS"]

_LOG = logging.getLogger(__name__)


def _finite(d):
    if isinstance(d, dict):
        return {k: _finite(v) for k, v in d.items()}
    if isinstance(d, list | tuple):
        return [_finite(v) for v in d]
    if isinstance(d, float) and not np.isfinite(d):
        return None
    return d


def _approx_position(rec, cfg: ReceiverConfig):
    if cfg.approx_ecef_m is not None:
        return np.asarray(cfg.approx_ecef_m, dtype=float)
    if "/reference" in rec.topics():
        rows = rec.read_sensor("/reference")
        if rows.size:
            return np.array([rows["x_m"][0], rows["y_m"][0], rows["z_m"][0]])
    return None


def receive(
    recording,
    out,
    *,
    mode: str = "scalar",
    cfg: ReceiverConfig | None = None,
    band: str = "L1",
    start_s: float = 0.0,
    duration_s: float | None = None,
    fixes_csv=None,
    nmea=None,
    rinex_obs=None,
    progress: Callable[[float], None] | None = None,
) -> dict:
    """Run ``mode`` over ``recording`` (a path, or an open ``RecordingReader`` that stays open) and
    write ``out`` (+ optional CSV / NMEA / RINEX files).

    ``progress`` is called with the signal seconds processed by each block. Returns the summary."""
    cfg = cfg or ReceiverConfig()
    if start_s < 0 or (duration_s is not None and duration_s <= 0):
        raise ConfigError(f"--start must be >= 0 and --duration > 0 (got {start_s}, {duration_s})")
    if isinstance(recording, RecordingReader):
        rec, scope = recording, contextlib.nullcontext()
        recording = recording.path
    else:
        rec = open_recording(recording)
        scope = rec
    with scope:
        if band not in rec.bands:
            raise NotFoundError(f"{recording} has no band {band!r} (bands: {', '.join(rec.bands)})")
        info = rec.bands[band]
        nav_text = rec.nav_text()
        nav = parse_nav(nav_text, source=f"{recording}:/nav") if nav_text else None
        if cfg.start in ("warm", "hot") and nav is None:
            raise InputFormatError(
                f"a {cfg.start} start needs the recording's /nav, and {recording} has none"
            )
        approx = _approx_position(rec, cfg) if cfg.start == "hot" else None
        if cfg.start == "hot" and approx is None:
            raise ConfigError(
                "a hot start needs an approximate position: set approx_ecef_m in the receiver "
                "configuration or use a recording with /reference"
            )
        rx = make_receiver(
            mode,
            cfg,
            sample_rate_hz=info.sample_rate_hz,
            if_freq_hz=info.if_freq_hz,
            nav=nav,
            approx_ecef_m=approx,
            sensors=_sensors(rec, mode),
        )
        files = _open_outputs(fixes_csv, nmea, rinex_obs, approx)
        writer = ResultWriter(Path(out))
        try:
            for blk in rec.iter_blocks(band, start_s, duration_s):
                for ep in rx.process_block(blk):
                    _emit(writer, files, ep)
                if progress is not None:
                    progress(blk.samples.size / info.sample_rate_hz)
            summary = _finite(
                dict(
                    rx.summary(),
                    recording=str(recording),
                    mode=mode,
                    start=cfg.start,
                    sample_rate_hz=info.sample_rate_hz,
                )
            )
            writer.close({"summary": summary, "config": cfg.model_dump(mode="json")})
        except BaseException:
            writer.abort()
            raise
        finally:
            for k, f in files.items():
                if not k.endswith("_writer"):
                    f.close()
    return summary


def _sensors(rec, mode: str):
    """Sensor batches for the coupled modes (None for GNSS-only modes or without an /imu log)."""
    if mode == "scalar" or "/imu" not in rec.topics():
        return None
    from replaybench.receiver.fusion.coupled import sensor_batches

    topics = {t: rec.read_sensor(t) for t in ("/imu", "/odometer", "/visual") if t in rec.topics()}
    return sensor_batches(topics)


def _open_outputs(fixes_csv, nmea, rinex_obs, approx) -> dict:
    files = {}
    if fixes_csv:
        files["csv"] = open(fixes_csv, "w", encoding="utf-8", newline="")  # noqa: SIM115
        files["csv_writer"] = FixCsvWriter(files["csv"])
    if nmea:
        files["nmea"] = open(nmea, "w", encoding="ascii", newline="")  # noqa: SIM115
    if rinex_obs:
        files["rinex"] = open(rinex_obs, "w", encoding="ascii", newline="\n")  # noqa: SIM115
        files["rinex_writer"] = RinexObsWriter(files["rinex"], approx_ecef_m=approx)
    return files


_CHANNEL_FIELDS = tuple(f.name for f in dataclasses.fields(ChannelStatus))  # flat scalars: no deep copy


def _emit(writer: ResultWriter, files: dict, ep) -> None:
    t = ep.t_gps_s
    writer.put("/rx/fix", t, fix_record(ep.fix, ep.reason))
    channels = [{k: getattr(c, k) for k in _CHANNEL_FIELDS} for c in ep.channels]
    writer.put("/rx/channels", t, {"t_gps_s": t, "channels": channels})
    writer.put("/rx/observables", t, observation_records(t, ep.observations))
    loc = location_fix_record(ep.fix)
    if loc is not None:
        writer.put("/rx/location", t, loc)
    if "csv_writer" in files:
        files["csv_writer"].write(ep.fix)
    if "nmea" in files:
        files["nmea"].write(nmea_gga(ep.fix) + nmea_rmc(ep.fix))
    if "rinex_writer" in files and ep.observations:
        files["rinex_writer"].write_epoch(ep.observations[0].t_gps_s, ep.observations)


def read_result_fix_records(path) -> list[dict]:
    """The /rx/fix payloads of a result MCAP, in order."""
    return read_result_topic(path, "/rx/fix")
