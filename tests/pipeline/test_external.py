"""Receiver mode gnss-sdr: configuration, NMEA ingest into a result MCAP, errors, and (slow, when the
Debian binary is installed) a real cold-start run on a synthesized open-sky scenario."""

from __future__ import annotations

import json
import os
import shutil
import stat
import sys
from pathlib import Path

import numpy as np
import pytest

from replaybench.core.errors import ConfigError, ExternalToolError
from replaybench.core.frames import enu_to_ecef, geodetic_to_ecef
from replaybench.core.gpstime import NS_PER_S, parse_gps_time
from replaybench.core.records import BandInfo, Fix
from replaybench.pipeline.external import (
    GnssSdrOptions,
    configure,
    gnss_sdr_options,
    nmea_epochs,
    run_gnss_sdr,
)
from replaybench.pipeline.results import read_result_channels, read_result_fixes, read_result_metadata
from replaybench.pipeline.run import load_run_file, run_spec
from replaybench.receiver.config import ReceiverConfig
from replaybench.receiver.outputs import nmea_checksum, nmea_gga, nmea_rmc
from replaybench.store.gnss_sdr_conf import gnss_sdr_config

REPO = Path(__file__).resolve().parents[2]
POSITION = (45.0625, 7.6622, 250.0)
START = "2022-01-01T12:00:00"

SCENARIO = f"""
name: ext-{{name}}
seed: 11
duration_s: {{duration}}
start_gps: {START}
nav: {REPO / "scenarios" / "data" / "brdc0010.22n"}
frontend: {{{{sample_rate_hz: 4.0e6, if_freq_hz: 0.0, bandwidth_hz: 2.5e6, sample_format: ci8}}}}
trajectory: {{{{type: static, position: [{POSITION[0]}, {POSITION[1]}, {POSITION[2]}]}}}}
environment: {{{{type: open-sky}}}}
signals: {{{{cn0_dbhz: {{cn0}}, iono: true, tropo: true, elevation_mask_deg: 5}}}}
receiver: {{receiver}}
"""

# one epoch exactly as GNSS-SDR 0.0.17 writes it (GSA: PRNs, PDOP/HDOP/VDOP; GSV: PRN, el, az, SNR)
GSA_GSV = [
    "GPGSA,A,3,17,19,20,23,24,30,,,,,,,5.5,1.2,5.4,1",
    "GPGSV,2,1,06,17,16,113,45,19,06,136,44,20,11,188,45,23,19,318,46,1",
    "GPGSV,2,2,06,24,24,267,46,30,26,071,47,,,,,,,,,1",
]


def _info() -> BandInfo:
    return BandInfo(band="L1", sample_rate_hz=4.0e6, center_freq_hz=1575.42e6, if_freq_hz=0.0,
                    sample_format="ci8", bits=8, iq_conjugate=False, block_samples=400_000)


def _value(text: str, key: str) -> str:
    hits = [ln.split("=", 1)[1] for ln in text.splitlines() if ln.startswith(key + "=")]
    assert len(hits) == 1, (key, hits)
    return hits[0]


def test_configure_carries_the_experiment_settings(tmp_path):
    base = gnss_sdr_config(_info(), "ci8", tmp_path / "s.dat")
    cfg = ReceiverConfig.from_dict({"n_channels": 6, "pvt": {"rate_hz": 2.0, "elevation_mask_deg": 7.5,
                                                            "iono_model": "off"},
                                    "acquisition": {"doppler_max_hz": 6000}})
    opts = gnss_sdr_options({"overrides": {"Tracking_1C.dll_bw_hz": 1.0, "PVT.new_key": True}})
    text = configure(base, cfg, opts, n_samples=1234, output_dir=tmp_path)
    assert _value(text, "Channels_1C.count") == "6"
    assert _value(text, "PVT.output_rate_ms") == "500"
    assert _value(text, "PVT.elevation_mask") == "7.5"
    assert _value(text, "PVT.iono_model") == "OFF" and _value(text, "PVT.trop_model") == "Saastamoinen"
    assert _value(text, "Acquisition_1C.doppler_max") == "6000"
    assert _value(text, "SignalSource.samples") == "1234"
    assert _value(text, "Tracking_1C.dll_bw_hz") == "1.0" and _value(text, "PVT.new_key") == "true"
    assert _value(text, "PVT.nmea_dump_filename") == "gnss-sdr.nmea"
    assert _value(text, "PVT.output_path") == str(tmp_path)


def test_configure_rejects_what_gnss_sdr_cannot_do(tmp_path):
    base = gnss_sdr_config(_info(), "ci8", tmp_path / "s.dat")
    with pytest.raises(ConfigError, match="rate_hz=3"):
        configure(base, ReceiverConfig.from_dict({"pvt": {"rate_hz": 3.0}}), GnssSdrOptions(), n_samples=0,
                  output_dir=tmp_path)
    with pytest.raises(ConfigError, match="cold start"):
        configure(base, ReceiverConfig(start="hot"), GnssSdrOptions(), n_samples=0, output_dir=tmp_path)
    with pytest.raises(ConfigError, match="not a GNSS-SDR key"):
        gnss_sdr_options({"overrides": {"no_dot": 1}})
    with pytest.raises(ConfigError, match="receiver.gnss_sdr.timeout_s"):
        gnss_sdr_options({"timeout_s": -1})
    with pytest.raises(ConfigError, match="receiver.gnss_sdr.bogus"):
        gnss_sdr_options({"bogus": 1})


def _nmea(t_gps_s: list[float], offsets_enu_m: list[tuple[float, float, float]]) -> str:
    """GGA/RMC from the built-in writers + GNSS-SDR's GSA/GSV lines, one epoch per time."""
    ref = geodetic_to_ecef(*POSITION).reshape(3)
    out = []
    for t, enu in zip(t_gps_s, offsets_enu_m, strict=True):
        fix = Fix(t_gps_s=t, ecef_m=enu_to_ecef(np.array(enu), ref).reshape(3), vel_ecef_mps=np.zeros(3),
                  clock_bias_m=0.0, clock_drift_mps=0.0, n_sats=6, valid=True, hdop=1.2)
        out.append(nmea_rmc(fix) + nmea_gga(fix))
        out.extend(f"${body}*{nmea_checksum(body)}\r\n" for body in GSA_GSV)
    return "".join(out)


def test_nmea_epochs_reads_gsa_and_gsv():
    t0 = parse_gps_time(START) / NS_PER_S
    eps = nmea_epochs(_nmea([t0 + 43.0], [(0.0, 0.0, 0.0)]))
    assert len(eps) == 1
    (tod, ep), = eps.items()
    assert tod == pytest.approx(12 * 3600 + 25.0)  # 12:00:43 GPS = 12:00:25 UTC (18 leap seconds)
    assert ep.n_sats == 6 and ep.prns == (17, 19, 20, 23, 24, 30)
    assert (ep.pdop, ep.hdop, ep.vdop) == (5.5, 1.2, 5.4)
    assert ep.sats[0] == (17, 16.0, 113.0, 45.0) and ep.sats[-1] == (30, 26.0, 71.0, 47.0)
    assert len(ep.sats) == 6


def _fake_gnss_sdr(tmp_path: Path, nmea_text: str | None, fail: bool = False) -> Path:
    """A stand-in executable: prints progress like gnss-sdr and copies a prepared NMEA file to
    PVT.output_path/PVT.nmea_dump_filename of the configuration it is given."""
    src = tmp_path / "prepared.nmea"
    if nmea_text is not None:
        src.write_text(nmea_text)
    exe = tmp_path / "fake-gnss-sdr"
    exe.write_text(f"""#!{sys.executable}
import shutil, sys
conf = [a.split("=", 1)[1] for a in sys.argv if a.startswith("--config_file=")]
if "--version" in sys.argv:
    print("gnss-sdr version 9.9.9-fake"); sys.exit(0)
kv = dict(l.strip().split("=", 1) for l in open(conf[0]) if "=" in l and not l.startswith(";"))
print("Current receiver time: 1 s", flush=True)
print("Current receiver time: 2 s", flush=True)
if {fail!r}:
    print("E20261213 file_source_base.cc:504] Unable to open the samples file, exiting the program.")
    print("Unable to connect flowgraph")
    sys.exit(0)
if {nmea_text is not None!r}:
    shutil.copyfile({str(src)!r}, kv["PVT.output_path"] + "/" + kv["PVT.nmea_dump_filename"])
print("GNSS-SDR program ended.")
""")
    exe.chmod(exe.stat().st_mode | stat.S_IXUSR)
    return exe


@pytest.fixture(scope="module")
def short_rec(tmp_path_factory):
    from replaybench.pipeline.synthesize import synthesize_file

    d = tmp_path_factory.mktemp("ext")
    sc = d / "s.yaml"
    sc.write_text(SCENARIO.format(name="short", duration=2, cn0=45, receiver="{mode: scalar}"))
    synthesize_file(sc, d / "rec.mcap")
    return d / "rec.mcap"


def test_fake_gnss_sdr_output_becomes_a_result_mcap(short_rec, tmp_path):
    t0 = parse_gps_time(START) / NS_PER_S
    nmea = _nmea([t0 + 0.0, t0 + 1.0], [(3.0, 4.0, 0.0), (0.0, -2.0, 1.0)])
    exe = _fake_gnss_sdr(tmp_path, nmea)
    out = tmp_path / "res" / "result.mcap"
    out.parent.mkdir()
    steps = []
    summary = run_gnss_sdr(short_rec, out, options=GnssSdrOptions(executable=str(exe)), progress=steps.append)
    assert steps == [1.0, 1.0]
    assert summary["valid_fixes"] == 2 and summary["ttff_s"] == pytest.approx(0.0)
    assert summary["gnss_sdr_version"] == "9.9.9-fake" and summary["tracked_prns"] == [17, 19, 20, 23, 24, 30]
    fixes = read_result_fixes(out)
    np.testing.assert_allclose(fixes.t_gps_s, [t0, t0 + 1.0], atol=1e-6)
    ref = geodetic_to_ecef(*POSITION).reshape(3)
    truth = enu_to_ecef(np.array([[3.0, 4.0, 0.0], [0.0, -2.0, 1.0]]), ref)
    err = np.linalg.norm(fixes.ecef_m - truth, axis=1)
    # the writer's resolution: 1e-4 arc-minute = 0.185 m in latitude (rounding ≤ 0.093 m), 0.13 m in
    # longitude at 45° (≤ 0.066 m), 1 cm in height: at most 0.115 m together
    assert np.all(err < 0.115)
    ch = read_result_channels(out)
    assert ch["prn"].size == 12 and set(ch["prn"]) == {17, 19, 20, 23, 24, 30}
    assert ch["cn0_dbhz"][ch["prn"] == 30].tolist() == [47.0, 47.0]
    meta = read_result_metadata(out)
    assert "PVT.nmea_dump_filename=gnss-sdr.nmea" in meta["gnss_sdr_config"]
    for name in ("gnss-sdr.conf", "gnss-sdr.log", "gnss-sdr.nmea"):
        assert (out.parent / "gnss-sdr" / name).exists(), name
    assert not list(out.parent.glob(".gnss-sdr-*")) and not list(out.parent.glob("*.dat"))


def test_missing_or_failing_gnss_sdr_is_a_clear_error(short_rec, tmp_path):
    with pytest.raises(ExternalToolError, match="not installed"):
        run_gnss_sdr(short_rec, tmp_path / "r.mcap", options=GnssSdrOptions(executable="no-such-gnss-sdr-x"))
    exe = _fake_gnss_sdr(tmp_path, None, fail=True)
    with pytest.raises(ExternalToolError, match="(?s)gnss-sdr failed.*Unable to connect flowgraph"):
        run_gnss_sdr(short_rec, tmp_path / "r.mcap", options=GnssSdrOptions(executable=str(exe)))
    assert not (tmp_path / "r.mcap").exists() and not list(tmp_path.glob(".gnss-sdr-*"))


def test_pipeline_dispatches_mode_gnss_sdr(short_rec, tmp_path):
    t0 = parse_gps_time(START) / NS_PER_S
    exe = _fake_gnss_sdr(tmp_path, _nmea([t0 + 1.0], [(1.0, 0.0, 0.0)]))
    sc = tmp_path / "s.yaml"
    sc.write_text(SCENARIO.format(name="fake", duration=2, cn0=45,
                                  receiver=f"{{mode: gnss-sdr, gnss_sdr: {{executable: {exe}}}}}"))
    res = run_spec(load_run_file(sc), tmp_path / "run")
    m = res.metrics
    assert m["n_scored"] == 1 and m["hpe_p95_m"] == pytest.approx(1.0, abs=0.12)
    assert m["availability_pct"] == 50.0 and m["ttff_s"] == pytest.approx(1.0)
    payload = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert payload["mode"] == "gnss-sdr" and payload["receiver_summary"]["valid_fixes"] == 1
    assert (tmp_path / "run" / "gnss-sdr" / "gnss-sdr.nmea").exists()
    bad = tmp_path / "bad.yaml"
    bad.write_text(SCENARIO.format(name="bad", duration=2, cn0=45, receiver="{mode: scalar, gnss_sdr: {}}"))
    with pytest.raises(ConfigError, match="only read by mode gnss-sdr"):
        run_spec(load_run_file(bad), tmp_path / "run2")


@pytest.mark.slow
@pytest.mark.gnss_sdr
@pytest.mark.skipif(shutil.which("gnss-sdr") is None, reason="gnss-sdr is not installed")
def test_gnss_sdr_cold_start_on_synthesized_open_sky(tmp_path):
    sc = tmp_path / "s.yaml"
    sc.write_text(SCENARIO.format(name="gnss-sdr", duration=66, cn0=47,
                                  receiver="{mode: gnss-sdr, start: cold, elevation_mask_deg: 5}"))
    # GNSS-SDR is not deterministic on identical input (docs/scoring.md; one run here read HPE95
    # 5.33 m, HPE50 1.84 m on 23 fixes): as in tests/crosscheck/test_gnss_sdr_synth.py, a second run
    # is taken only when the first misses, and both results are in the failure message
    spec, runs = load_run_file(sc), []
    for attempt in range(2):
        run_dir = tmp_path / ("run" if attempt == 0 else f"run{attempt}")
        m = run_spec(spec, run_dir, keep_recording=False).metrics
        runs.append({k: m[k] for k in (
            "n_epochs", "n_scored", "hpe_p50_m", "hpe_p95_m", "hpe_max_m", "ttff_s", "availability_pct")})
        print("gnss-sdr on synthesized open sky:", json.dumps(runs[-1]))
        assert m["n_scored"] >= 10, m
        if m["hpe_p95_m"] <= 5.0:
            break
    assert m["hpe_p95_m"] <= 5.0 and m["hpe_p50_m"] <= 3.0, runs
    assert m["ttff_s"] < 60.0
    assert (run_dir / "report.html").exists()
    assert os.path.getsize(run_dir / "gnss-sdr" / "gnss-sdr.log") > 0
