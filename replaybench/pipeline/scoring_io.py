"""Where scoring meets files: references from recordings / CSV / NMEA / a static position, and
fixes from result MCAPs / fixes CSV / NMEA logs."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from replaybench.core.errors import InputFormatError, NotFoundError
from replaybench.core.frames import geodetic_to_ecef
from replaybench.core.gpstime import NS_PER_S
from replaybench.core.trajfile import parse_static_position, read_trajectory
from replaybench.scoring.fixfile import read_fixes_text
from replaybench.scoring.series import FixSeries, ReferenceSeries
from replaybench.store.mcapio import MAGIC

__all__ = ["is_mcap", "reference_from_rows", "load_reference", "load_fixes"]

def is_mcap(path: str | Path) -> bool:
    """True when the file starts with the MCAP magic bytes."""
    try:
        with open(path, "rb") as fh:
            return fh.read(len(MAGIC)) == MAGIC
    except OSError as exc:
        raise InputFormatError(f"cannot read {path}: {exc.strerror}") from None


def reference_from_rows(rows: np.ndarray) -> ReferenceSeries:
    """REFERENCE_DTYPE rows → ReferenceSeries."""
    if rows.size == 0:
        raise NotFoundError("the reference trajectory is empty")
    pos = np.stack([rows["x_m"], rows["y_m"], rows["z_m"]], axis=1)
    vel = np.stack([rows["vx_mps"], rows["vy_mps"], rows["vz_mps"]], axis=1)
    return ReferenceSeries.from_arrays(rows["t_gps_s"], pos, vel)


def load_reference(reference: str | None, static_position: str | None,
                   start_gps_ns: int | None) -> tuple[ReferenceSeries, int | None]:
    """The reference and the recording start (ns) it implies, from one of: a recording with a
    /reference topic, a CSV/NMEA trajectory file, or ``LAT,LON,H``."""
    if (reference is None) == (static_position is None):
        raise InputFormatError("give exactly one of --reference FILE or --static-position LAT,LON,H")
    if static_position is not None:
        lat, lon, h = parse_static_position(static_position)
        return ReferenceSeries.static(geodetic_to_ecef(lat, lon, h)), start_gps_ns
    path = Path(reference)
    if not path.exists():
        raise NotFoundError(f"reference {path} does not exist")
    if is_mcap(path):
        from replaybench.store import open_recording

        with open_recording(path) as rec:
            if "/reference" not in rec.topics():
                raise NotFoundError(f"recording {path} has no /reference topic; give --reference CSV|NMEA "
                                    "or --static-position")
            return reference_from_rows(rec.read_sensor("/reference")), rec.start_gps_ns
    if start_gps_ns is None:
        start_gps_ns = 0
    return reference_from_rows(read_trajectory(path, start_gps_ns)), start_gps_ns or None


def load_fixes(path: str | Path, start_gps_ns: int | None) -> FixSeries:
    """Fixes from a result MCAP (/rx/fix), a fixes CSV or an NMEA GGA/RMC log."""
    path = Path(path)
    if not path.exists():
        raise NotFoundError(f"fixes file {path} does not exist")
    if is_mcap(path):
        from replaybench.pipeline.results import read_result_fixes

        return read_result_fixes(path)
    text = path.read_text(encoding="utf-8", errors="replace")
    return read_fixes_text(text, str(path), start_gps_ns)


def window_to_absolute(window: tuple[float, float] | None, start_gps_ns: int | None,
                       fixes: FixSeries) -> tuple[float, float] | None:
    """A window relative to the recording start (or to the first fix) → absolute GPS seconds."""
    if window is None:
        return None
    if start_gps_ns is not None:
        t0 = start_gps_ns / NS_PER_S
    elif len(fixes):
        t0 = float(np.min(fixes.t_gps_s))
    else:
        t0 = 0.0
    return t0 + window[0], t0 + window[1]
