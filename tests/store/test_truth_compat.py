"""Recordings written before /gnss/truth had ``cn0_filtered_dbhz``: they read with their own
dtype, the helper says the filtered C/N0 is unknown, and copies (writer, recover, cut-off
recover) bring them to the current layout with NaN in the added column."""

from __future__ import annotations

import numpy as np
import pytest

from replaybench.core import sensors
from replaybench.core.errors import ConfigError
from replaybench.core.gpstime import NS_PER_S, parse_gps_time
from replaybench.core.sensors import GNSS_TRUTH_DTYPE, conform_sensor_rows, truth_cn0_filtered_dbhz
from replaybench.store import RecordingWriter, open_recording, recover_recording

START = parse_gps_time("2022-01-01T12:00:00")
# the v1 layout as first shipped (commit d17d2e7 and before)
OLD_TRUTH_DTYPE = np.dtype([
    ("t_gps_s", "<f8"), ("prn", "<i2"), ("range_m", "<f8"), ("doppler_hz", "<f8"), ("cn0_dbhz", "<f8"),
    ("code_phase_chips", "<f8"), ("carrier_phase_cycles", "<f8"), ("visible", "<u1"),
])


def _old_rows(n: int = 30) -> np.ndarray:
    rows = np.zeros(n, OLD_TRUTH_DTYPE)
    rows["t_gps_s"] = START / NS_PER_S + np.arange(n) * 0.1
    rows["prn"] = 5
    rows["range_m"] = 2.2e7 + np.arange(n)
    rows["cn0_dbhz"] = 44.0
    rows["visible"] = 1
    return rows


def _write(path, truth_rows) -> None:
    with RecordingWriter(path, start_gps_ns=START, title="t", provenance={"kind": "test"}) as w:
        w.add_band("L1", sample_rate_hz=200_000.0, center_freq_hz=1575.42e6, if_freq_hz=0.0,
                   sample_format="ci16", bits=16)
        w.write_iq("L1", np.zeros(2 * 40_000, np.int16))
        w.write_sensor("/gnss/truth", truth_rows)


@pytest.fixture
def old_recording(tmp_path, monkeypatch):
    """A recording whose truth channel has the old dtype, written the way the old code did."""
    path = tmp_path / "old.mcap"
    with monkeypatch.context() as m:
        m.setitem(sensors.SENSOR_TOPICS, "/gnss/truth", OLD_TRUTH_DTYPE)
        _write(path, _old_rows())
    return path


def test_old_recording_reads_with_its_own_dtype(old_recording):
    with open_recording(old_recording) as rec:
        truth = rec.read_sensor("/gnss/truth")
    assert truth.dtype == OLD_TRUTH_DTYPE
    assert np.array_equal(truth, _old_rows())
    assert truth_cn0_filtered_dbhz(truth) is None


def test_copying_old_rows_fills_the_new_column_with_nan(old_recording, tmp_path):
    with open_recording(old_recording) as rec:
        truth = rec.read_sensor("/gnss/truth")
    out = tmp_path / "copy.mcap"
    _write(out, truth)  # as impair does (it copies every sensor topic through write_sensor)
    with open_recording(out) as rec:
        copied = rec.read_sensor("/gnss/truth")
    assert copied.dtype == GNSS_TRUTH_DTYPE
    for name in OLD_TRUTH_DTYPE.names:
        assert np.array_equal(copied[name], truth[name])
    assert np.all(np.isnan(copied["cn0_filtered_dbhz"]))
    assert truth_cn0_filtered_dbhz(copied) is None


@pytest.mark.parametrize("cut", [None, -200])
def test_recover_of_old_recording(old_recording, tmp_path, cut):
    src = old_recording
    if cut is not None:  # cut off mid-write: no footer, no summary
        src = tmp_path / "cut.mcap"
        src.write_bytes(old_recording.read_bytes()[:cut])
    out = tmp_path / "fixed.mcap"
    recover_recording(src, out)
    with open_recording(out) as rec:
        truth = rec.read_sensor("/gnss/truth")
    assert truth.dtype == GNSS_TRUTH_DTYPE
    assert np.array_equal(truth["range_m"], _old_rows()["range_m"])
    assert np.all(np.isnan(truth["cn0_filtered_dbhz"]))


def test_new_rows_keep_their_filtered_value():
    rows = np.zeros(3, GNSS_TRUTH_DTYPE)
    rows["cn0_dbhz"] = 45.0
    rows["cn0_filtered_dbhz"] = 44.77
    assert conform_sensor_rows("/gnss/truth", rows) is rows
    assert np.array_equal(truth_cn0_filtered_dbhz(rows), [44.77] * 3)


def test_unrelated_layouts_are_refused():
    bad = np.zeros(2, [("t_gps_s", "<f8"), ("prn", "<i2")])  # missing fields that were never optional
    with pytest.raises(ConfigError, match="/gnss/truth"):
        conform_sensor_rows("/gnss/truth", bad)
    extra = np.zeros(2, GNSS_TRUTH_DTYPE.descr + [("extra", "<f8")])
    with pytest.raises(ConfigError, match="older layout"):
        conform_sensor_rows("/gnss/truth", extra)
    with pytest.raises(ConfigError, match="unknown sensor topic"):
        conform_sensor_rows("/nope", bad)
