"""`replaybench synth`: a scenario becomes a complete recording (IQ, nav, sensors, truth)."""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import numpy as np
import pytest

from replaybench.cli import main
from replaybench.core.errors import ConfigError
from replaybench.pipeline.synthesize import build_generator, synthesize_file
from replaybench.store.reader import open_recording
from replaybench.synth.scenario import load_scenario

REPO = Path(__file__).resolve().parents[2]
DEMO = REPO / "scenarios" / "demo-static.yaml"


def test_synth_writes_every_topic(tmp_path):
    out = tmp_path / "rec.mcap"
    res = synthesize_file(DEMO, out, duration_s=1.0, seed=3)
    assert res.n_blocks == 10 and len(res.prns) == 10
    with open_recording(out) as rec:
        topics = rec.topics()
        for t in ("/iq/L1", "/nav", "/reference", "/imu", "/odometer", "/visual", "/gnss/truth"):
            assert t in topics, t
        assert rec.n_samples("L1") == 4_000_000
        assert rec.verify() == {"L1": True}
        prov = rec.meta["provenance"]
        assert prov["kind"] == "synthesized" and prov["seed"] == 3 and prov["scenario"] == "demo-static"
        assert prov["scenario_text"] == DEMO.read_text()
        assert rec.nav_text() == (REPO / "scenarios" / "data" / "brdc0010.22n").read_text()
        truth = rec.read_sensor("/gnss/truth")
        assert truth.size == 10 * 10  # 10 Hz × 10 satellites
        # 2.5 MHz, 15 taps, 4 Msps: 0.229 dB (tests/synth/test_filter_loss.py), once in the metadata
        assert prov["frontend_filter_loss_db"] == pytest.approx(0.229, abs=0.005)
        loss = truth["cn0_dbhz"] - truth["cn0_filtered_dbhz"]
        np.testing.assert_allclose(loss, prov["frontend_filter_loss_db"], atol=1e-9)
        np.testing.assert_allclose(np.unique(truth["t_gps_s"]) - rec.start_gps_ns / 1e9, np.arange(10) * 0.1,
                                   atol=1e-6)
        ref = rec.read_sensor("/reference")
        assert ref.size == 11  # 10 Hz, both ends
        assert rec.read_sensor("/imu").size == 400


def test_recording_iq_equals_generator_output_and_is_reproducible(tmp_path):
    sc, _ = load_scenario(DEMO, duration_s=0.3)
    gen = build_generator(sc, DEMO.parent)[0]
    direct = hashlib.sha256(b"".join(bytes(b.raw) for b in gen)).hexdigest()
    threaded = hashlib.sha256(b"".join(bytes(b.raw) for b in gen.blocks(workers=2))).hexdigest()
    assert threaded == direct
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    synthesize_file(DEMO, a, duration_s=0.3)
    synthesize_file(DEMO, b, duration_s=0.3)
    with open_recording(a) as ra, open_recording(b) as rb:
        assert ra.meta["sha256"]["L1"] == rb.meta["sha256"]["L1"] == direct


def test_cli_synth_and_errors(tmp_path, capsys):
    scen = tmp_path / "s.yaml"
    shutil.copy(DEMO, scen)
    (tmp_path / "data").mkdir()
    shutil.copy(REPO / "scenarios" / "data" / "brdc0010.22n", tmp_path / "data" / "brdc0010.22n")
    out = tmp_path / "r.mcap"
    assert main(["synth", str(scen), "--out", str(out), "--duration", "0.2", "--seed", "5", "--workers", "2",
                 "--json"]) == 0
    assert '"blocks": 2' in capsys.readouterr().out and out.is_file()
    bad = tmp_path / "bad.yaml"
    bad.write_text(DEMO.read_text().replace("cn0_dbhz: 45", "cn0_dbhz: 450"))
    assert main(["synth", str(bad), "--out", str(tmp_path / "x.mcap")]) == 2
    assert "signals.cn0_dbhz" in capsys.readouterr().err
    assert not (tmp_path / "x.mcap").exists()


def test_missing_nav_file_names_the_field(tmp_path):
    scen = tmp_path / "s.yaml"
    shutil.copy(DEMO, scen)
    with pytest.raises(ConfigError, match="field 'nav'"):
        synthesize_file(scen, tmp_path / "r.mcap", duration_s=0.1)
