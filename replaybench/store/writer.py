"""Streaming writer of v1 recordings: IQ block by block with bounded memory, atomic on success.

The file is written to ``<path>.tmp-<pid>``; :meth:`RecordingWriter.close` writes the summary,
fsyncs and renames it into place, :meth:`RecordingWriter.abort` (or an exception inside the
``with`` block) removes it, so a failed import never leaves a partial recording behind."""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from replaybench import __version__
from replaybench.core.errors import ConfigError
from replaybench.core.gpstime import NS_PER_S, format_gps_time
from replaybench.core.records import BandInfo
from replaybench.core.sampleformat import SampleFormat, get_format
from replaybench.core.sensors import SENSOR_TOPICS, conform_sensor_rows
from replaybench.store.format import (
    FORMAT_VERSION,
    IQ_ENCODING,
    METADATA_NAME,
    NAV_ENCODING,
    NAV_TOPIC,
    OPEN_METADATA_NAME,
    PROFILE,
    SENSOR_ENCODING,
    band_to_channel_metadata,
    default_block_samples,
    dtype_to_text,
    iq_topic,
)
from replaybench.store.mcapio import McapFileWriter

__all__ = ["RecordingWriter", "recording_metadata"]

log = logging.getLogger(__name__)

SENSOR_BATCH_S = 1.0  # one sensor message per ~1 s of rows


@dataclass(slots=True)
class _BandState:
    info: BandInfo
    fmt: SampleFormat
    channel_id: int
    block_bytes: int
    pending: bytearray
    sha: hashlib._Hash
    unit_bytes: int
    n_samples: int = 0  # samples written into complete blocks so far
    n_blocks: int = 0


@dataclass(slots=True)
class _SensorState:
    channel_id: int
    dtype: np.dtype
    pending: list
    t_first_s: float | None = None
    t_last_s: float = -np.inf
    n_messages: int = 0


def recording_metadata(*, start_gps_ns: int, title: str, site: str, frontend: str,
                       provenance: dict, sha256: dict[str, str] | None) -> dict[str, str]:
    """The ``replaybench.recording`` metadata map (all values are strings, as MCAP requires)."""
    meta = {
        "format_version": str(FORMAT_VERSION),
        "title": title,
        "site": site,
        "start_gps_ns": str(int(start_gps_ns)),
        "start_gps": format_gps_time(start_gps_ns),
        "frontend": frontend,
        "provenance": json.dumps(provenance, sort_keys=True, default=str),
    }
    for band, digest in (sha256 or {}).items():
        meta[f"sha256_{band}"] = digest
    return meta


class RecordingWriter:
    """Write one recording. Use as a context manager; see the module docstring."""

    def __init__(self, path, *, start_gps_ns: int, title: str = "", site: str = "", frontend: str = "",
                 provenance: dict | None = None, chunk_crc: bool = True) -> None:
        if int(start_gps_ns) < 0:
            raise ConfigError(f"start_gps_ns must be >= 0 (GPS epoch), got {start_gps_ns}")
        self.path = Path(path)
        self.tmp_path = self.path.with_name(f"{self.path.name}.tmp-{os.getpid()}")
        self.start_gps_ns = int(start_gps_ns)
        self._meta_args = dict(start_gps_ns=self.start_gps_ns, title=title, site=site, frontend=frontend,
                               provenance=dict(provenance or {}))
        self._bands: dict[str, _BandState] = {}
        self._sensors: dict[str, _SensorState] = {}
        self._nav_channel: int | None = None
        self._n_nav = 0
        self._closed = False
        # sha256 runs in a helper thread (hashlib releases the GIL) while the block is written
        self._hasher = ThreadPoolExecutor(max_workers=1, thread_name_prefix="rb-sha256")
        self._crc_pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="rb-crc32")
        self._hashing: list[Future] = []
        self._file = open(self.tmp_path, "wb", buffering=0)  # noqa: SIM115 - closed in close()/abort()
        try:
            self._mcap = McapFileWriter(self._file, chunk_crc=chunk_crc, crc_pool=self._crc_pool)
            self._mcap.start(PROFILE, f"replaybench/{__version__}")
            self._mcap.add_metadata(OPEN_METADATA_NAME, recording_metadata(**self._meta_args, sha256=None))
        except BaseException:
            self.abort()
            raise

    # -- context manager -------------------------------------------------------------------
    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    # -- IQ ------------------------------------------------------------------------------------
    def add_band(self, band: str, *, sample_rate_hz: float, center_freq_hz: float, if_freq_hz: float,
                 sample_format: str, bits: int, iq_conjugate: bool = False,
                 block_samples: int | None = None) -> None:
        """Declare an IQ band (one ``/iq/<band>`` channel). Must precede ``write_iq(band, ...)``."""
        self._check_open()
        if band in self._bands:
            raise ConfigError(f"band {band!r} was already added")
        if not band or "/" in band:
            raise ConfigError(f"band name {band!r} must be non-empty without '/' (e.g. L1)")
        if not np.isfinite(sample_rate_hz) or sample_rate_hz <= 0:
            raise ConfigError(f"sample_rate_hz must be a positive number, got {sample_rate_hz}")
        for name, value in (("center_freq_hz", center_freq_hz), ("if_freq_hz", if_freq_hz)):
            if not np.isfinite(value):
                raise ConfigError(f"{name} must be finite, got {value}")
        fmt = get_format(sample_format)
        if not 1 <= int(bits) <= fmt.bits:
            raise ConfigError(f"bits must be in [1, {fmt.bits}] for {fmt.name}, got {bits}")
        if block_samples is None:
            block_samples = default_block_samples(sample_rate_hz, sample_format)
        if block_samples <= 0 or block_samples % fmt.samples_per_byte_unit:
            raise ConfigError(f"block_samples must be a positive multiple of "
                              f"{fmt.samples_per_byte_unit} for {fmt.name}, got {block_samples}")
        info = BandInfo(band=band, sample_rate_hz=float(sample_rate_hz), center_freq_hz=float(center_freq_hz),
                        if_freq_hz=float(if_freq_hz), sample_format=fmt.name, bits=int(bits),
                        iq_conjugate=bool(iq_conjugate), block_samples=int(block_samples))
        channel_id = self._mcap.add_channel(iq_topic(band), IQ_ENCODING, band_to_channel_metadata(info))
        self._bands[band] = _BandState(info=info, fmt=fmt, channel_id=channel_id,
                                       block_bytes=fmt.nbytes(info.block_samples), pending=bytearray(),
                                       sha=hashlib.sha256(),
                                       unit_bytes=fmt.nbytes(fmt.samples_per_byte_unit))

    def write_iq(self, band: str, raw) -> None:
        """Append consecutive raw samples (bytes or ndarray in the band's format), any length in
        whole byte units. Cut into blocks of ``block_samples``; memory stays within one block."""
        self._check_open()
        st = self._band(band)
        view = memoryview(raw if not isinstance(raw, np.ndarray) else np.ascontiguousarray(raw)).cast("B")
        if len(view) % st.unit_bytes:
            raise ConfigError(f"write_iq({band!r}): {len(view)} bytes is not a whole number of "
                              f"{st.fmt.name} samples ({st.unit_bytes}-byte units)")
        if st.pending:
            take = min(len(view), st.block_bytes - len(st.pending))
            st.pending += view[:take]
            view = view[take:]
            if len(st.pending) == st.block_bytes:
                self._emit_block(st, memoryview(st.pending))
                st.pending = bytearray()
        while len(view) >= st.block_bytes:
            self._emit_block(st, view[:st.block_bytes])
            view = view[st.block_bytes:]
        if len(view):
            st.pending += view
        self._wait_hashes()  # the caller may reuse ``raw`` once we return

    def _wait_hashes(self) -> None:
        for fut in self._hashing:
            fut.result()
        self._hashing.clear()
        self._mcap.wait()

    def _emit_block(self, st: _BandState, payload: memoryview) -> None:
        n = st.fmt.nsamples(len(payload))
        index = st.info.first_sample_index + st.n_samples
        log_ns = self.start_gps_ns + round(index * NS_PER_S / st.info.sample_rate_hz)
        self._hashing.append(self._hasher.submit(st.sha.update, payload))
        self._mcap.write_chunk([(st.channel_id, st.n_blocks, log_ns, payload)])
        st.n_samples += n
        st.n_blocks += 1

    def _band(self, band: str) -> _BandState:
        try:
            return self._bands[band]
        except KeyError:
            raise ConfigError(f"band {band!r} was not added (call add_band first)") from None

    # -- sensors ---------------------------------------------------------------------------------
    def write_sensor(self, topic: str, rows: np.ndarray) -> None:
        """Append rows (structured array with the topic's dtype from core.sensors.SENSOR_TOPICS,
        or an older layout of it: core.sensors.conform_sensor_rows), in non-decreasing
        ``t_gps_s``; batched into ~1 s messages."""
        self._check_open()
        st = self._sensor(topic)
        rows = conform_sensor_rows(topic, np.asarray(rows)).reshape(-1)
        if rows.size == 0:
            return
        t = rows["t_gps_s"]
        if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0) or t[0] < st.t_last_s:
            raise ConfigError(f"{topic} rows must have finite, non-decreasing t_gps_s")
        st.t_last_s = float(t[-1])
        st.pending.append(rows.copy())
        if st.t_first_s is None:
            st.t_first_s = float(t[0])
        if st.t_last_s - st.t_first_s >= SENSOR_BATCH_S:
            self._flush_sensor(st, final=False)

    def write_sensor_message(self, topic: str, rows: np.ndarray) -> None:
        """Write ``rows`` as exactly one message (used by recover to keep the batching)."""
        self._check_open()
        st = self._sensor(topic)
        self._flush_sensor(st, final=True)
        self._emit_sensor(st, conform_sensor_rows(topic, np.asarray(rows)).reshape(-1))

    def _sensor(self, topic: str) -> _SensorState:
        if topic not in self._sensors:
            if topic not in SENSOR_TOPICS:
                raise ConfigError(f"unknown sensor topic {topic!r}; known: {', '.join(SENSOR_TOPICS)}")
            dtype = SENSOR_TOPICS[topic]
            meta = {"dtype": dtype_to_text(dtype), "batch_s": repr(SENSOR_BATCH_S)}
            channel_id = self._mcap.add_channel(topic, SENSOR_ENCODING, meta)
            self._sensors[topic] = _SensorState(channel_id=channel_id, dtype=dtype, pending=[])
        return self._sensors[topic]

    def _flush_sensor(self, st: _SensorState, final: bool) -> None:
        if not st.pending:
            return
        rows = np.concatenate(st.pending)
        st.pending, st.t_first_s = [], None
        while rows.size:
            t = rows["t_gps_s"]
            cut = int(np.searchsorted(t, t[0] + SENSOR_BATCH_S, side="left"))
            if cut >= rows.size and not final:
                st.pending, st.t_first_s = [rows], float(t[0])
                return
            cut = max(cut, 1)
            self._emit_sensor(st, rows[:cut])
            rows = rows[cut:]

    def _emit_sensor(self, st: _SensorState, rows: np.ndarray) -> None:
        if rows.size == 0:
            return
        log_ns = max(0, round(float(rows["t_gps_s"][0]) * NS_PER_S))
        self._mcap.write_chunk([(st.channel_id, st.n_messages, log_ns, rows.tobytes())])
        st.n_messages += 1

    # -- navigation ------------------------------------------------------------------------------
    def attach_nav(self, rinex_text: str, name: str = "nav.rnx", records: list[dict] | None = None) -> None:
        """Attach the RINEX navigation file verbatim, plus parsed records (one JSON message each)
        on ``/nav`` when the caller has them."""
        self._check_open()
        if not isinstance(rinex_text, str) or not rinex_text.strip():
            raise ConfigError("navigation data is empty")
        self._mcap.add_attachment(Path(name).name, "text/x-rinex-nav", rinex_text.encode(), self.start_gps_ns)
        if records:
            self.write_nav_records(records, source=Path(name).name)

    def write_nav_records(self, records: list[dict], source: str = "") -> None:
        """Store parsed navigation records on ``/nav`` (one JSON message each, one chunk)."""
        self._check_open()
        if self._nav_channel is None:
            self._nav_channel = self._mcap.add_channel(NAV_TOPIC, NAV_ENCODING, {"source": source})
        msgs = []
        for rec in records:
            log_ns = rec.get("t_gps_ns") if isinstance(rec, dict) else None
            if not isinstance(log_ns, int | np.integer) or log_ns < 0:
                log_ns = self.start_gps_ns
            msgs.append((self._nav_channel, self._n_nav, int(log_ns),
                         json.dumps(rec, default=_json_default).encode()))
            self._n_nav += 1
        if msgs:
            self._mcap.write_chunk(msgs)

    # -- finishing -------------------------------------------------------------------------------
    def close(self) -> None:
        """Flush the partial last blocks/batches, write metadata and summary, fsync, rename."""
        if self._closed:
            return
        try:
            for st in self._bands.values():
                if st.pending:
                    self._emit_block(st, memoryview(st.pending))
                    st.pending = bytearray()
            for st in self._sensors.values():
                self._flush_sensor(st, final=True)
            self._wait_hashes()
            self._hasher.shutdown()
            self._crc_pool.shutdown()
            sha = {b: st.sha.hexdigest() for b, st in self._bands.items()}
            self._mcap.add_metadata(METADATA_NAME, recording_metadata(**self._meta_args, sha256=sha))
            self._mcap.finish()
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
            os.replace(self.tmp_path, self.path)
            _fsync_dir(self.path.parent)
        except BaseException:
            self.abort()
            raise
        self._closed = True
        log.info("wrote %s (%d bytes)", self.path, self.path.stat().st_size)

    def abort(self) -> None:
        """Drop the recording: close and delete the temporary file."""
        self._closed = True
        for pool in ("_hasher", "_crc_pool"):
            with contextlib.suppress(AttributeError):
                getattr(self, pool).shutdown(wait=True, cancel_futures=True)
        with contextlib.suppress(OSError, AttributeError):
            self._file.close()
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.tmp_path)

    def _check_open(self) -> None:
        if self._closed:
            raise ConfigError(f"recording {self.path} is already closed")


def _json_default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return str(obj)


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
