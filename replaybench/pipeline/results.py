"""Reading result MCAPs back: fixes for scoring, channel logs for plots."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import make_reader

from replaybench.core.errors import CorruptRecordingError, NotFoundError
from replaybench.scoring.series import FixSeries

__all__ = ["read_result_topic", "read_result_fixes", "read_result_channels", "read_result_metadata"]


def read_result_topic(path, topic: str, *, required: bool = False) -> list[dict]:
    """JSON payloads of one topic of a result MCAP, in log-time order. With ``required``, a file
    whose summary lists no channel on ``topic`` (e.g. a recording given by mistake) is an error."""
    out = []
    try:
        with open(path, "rb") as fh:
            reader = make_reader(fh)
            if required:
                summary = reader.get_summary()
                if summary is not None and not any(ch.topic == topic for ch in summary.channels.values()):
                    raise NotFoundError(f"{path} has no {topic} topic: it is not a result MCAP (give a "
                                        "run's result.mcap, a fixes CSV or an NMEA log)")
            for _schema, _channel, message in reader.iter_messages(topics=[topic]):
                out.append(json.loads(message.data))
    except (McapError, ValueError, EOFError, OSError) as exc:
        raise CorruptRecordingError(f"{path} is not a readable result MCAP ({exc})") from None
    return out


def read_result_metadata(path) -> dict:
    """The ``replaybench.result`` metadata (summary, config), values JSON-decoded."""
    try:
        with open(path, "rb") as fh:
            for meta in make_reader(fh).iter_metadata():
                if meta.name == "replaybench.result":
                    return {k: json.loads(v) for k, v in meta.metadata.items()}
    except (McapError, ValueError, EOFError, OSError) as exc:
        raise CorruptRecordingError(f"{path} is not a readable result MCAP ({exc})") from None
    return {}


def _vec(v) -> list[float]:
    return [np.nan if x is None else float(x) for x in (v or [None] * 3)]


def read_result_fixes(path) -> FixSeries:
    """/rx/fix → FixSeries (invalid epochs kept as invalid: they count against availability).

    A file without a /rx/fix channel (e.g. a recording given by mistake) is an error."""
    recs = read_result_topic(path, "/rx/fix", required=True)
    if not recs:
        return FixSeries.from_arrays(np.zeros(0), np.zeros((0, 3)))
    t = np.array([r["t_gps_s"] for r in recs], dtype=float)
    pos = np.array([_vec(r.get("ecef_m")) for r in recs])
    vel = np.array([_vec(r.get("vel_ecef_mps")) for r in recs])
    valid = np.array([bool(r.get("valid")) for r in recs])
    return FixSeries.from_arrays(t, pos, vel, valid)


def read_result_channels(path: str | Path) -> dict[str, np.ndarray]:
    """/rx/channels flattened: arrays t_gps_s, prn, cn0_dbhz, doppler_hz (one row per channel-epoch)."""
    t, prn, cn0, dop = [], [], [], []
    for rec in read_result_topic(path, "/rx/channels"):
        for ch in rec.get("channels", []):
            t.append(rec["t_gps_s"])
            prn.append(ch.get("prn", 0))
            cn0.append(np.nan if ch.get("cn0_dbhz") is None else ch["cn0_dbhz"])
            dop.append(np.nan if ch.get("doppler_hz") is None else ch["doppler_hz"])
    return {
        "t_gps_s": np.array(t, float),
        "prn": np.array(prn, int),
        "cn0_dbhz": np.array(cn0, float),
        "doppler_hz": np.array(dop, float),
    }
