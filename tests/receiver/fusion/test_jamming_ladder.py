"""The medium and strong levels of the jamming ladder (scenarios/campaigns/jamming-ladder.yaml, the
open-sky kart, 49 dB-Hz at zenith). Medium (about 12 dB C/N0 drop): GNSS-only and `tc` lose their fixes,
vector tracking (`utc`) keeps them (the thesis: 100 %). Strong: wideband
jamming that drops C/N0 by about 20 dB from 25 s to the end of the 60-s kart run. GNSS-only has no
fix over the jammed interval; `tc` and `utc` (GNSS/INS) coast on the INS alone, which is not a fix
after ``max_inertial_coast_s`` (at most the first jammed epoch counts, while the 1-s C/N0 estimates
still see the clear signal); ultra-tight vector tracking with odometer and camera keeps every fix
with HPE95 ≤ 20 m (the thesis: 100 %, 17 m). The whole ladder is bench/jamming_ladder.py."""

import json
from pathlib import Path

import numpy as np
import pytest

from replaybench.campaign.planner import plan_campaign
from replaybench.campaign.spec import load_campaign
from replaybench.pipeline.results import read_result_channels, read_result_topic
from replaybench.pipeline.run import run_spec
from replaybench.pipeline.stages import impair_stage, synth_stage

REPO = Path(__file__).resolve().parents[3]
CAMPAIGN = REPO / "scenarios" / "campaigns" / "jamming-ladder.yaml"


def _cells(level: str) -> dict:
    cells = plan_campaign(load_campaign(CAMPAIGN), CAMPAIGN.parent, [REPO / "scenarios"])
    return {c.axes["receiver"]: c.spec for c in cells if c.axes["impairments"] == level}


def _cn0_drop_db(result_mcap: Path, t0_gps_s: float, jam_start_s: float) -> float:
    ch = read_result_channels(result_mcap)
    t = ch["t_gps_s"] - t0_gps_s
    drops = []
    for prn in np.unique(ch["prn"]):
        m = (ch["prn"] == prn) & np.isfinite(ch["cn0_dbhz"])
        before, during = ch["cn0_dbhz"][m & (t >= 5) & (t < jam_start_s)], ch["cn0_dbhz"][m & (t >= 27)]
        if before.size >= 5 and during.size >= 5:
            drops.append(np.median(during) - np.median(before))
    return float(np.median(drops))


@pytest.fixture(scope="module")
def clean_kart(tmp_path_factory):
    spec = _cells("strong")["utc-ms"]
    clean = tmp_path_factory.mktemp("ladder") / "clean.mcap"
    synth_stage(spec.model_copy(update={"impairments": []}), clean, lambda f: None)
    return clean


@pytest.mark.slow
def test_medium_jamming_vector_tracking_keeps_its_fixes(tmp_path, clean_kart):
    cells = _cells("medium")
    jammed = tmp_path / "medium.mcap"
    impair_stage(clean_kart, jammed, cells["utc"].impairments, cells["utc"].seed, lambda f: None)
    res = {}
    for mode in ("tc", "utc"):
        run = cells[mode].model_copy(update={"scenario": None, "recording": str(jammed), "impairments": [],
                                             "base_dir": None})
        res[mode] = run_spec(run, tmp_path / mode).metrics
    assert res["tc"]["n_valid"] <= 1  # every C/N0 below the 38 dB-Hz TC mask, INS-only coasting
    assert res["utc"]["availability_pct"] >= 95.0 and res["utc"]["hpe_p95_m"] <= 20.0


@pytest.mark.slow
def test_strong_jamming_only_utc_ms_keeps_its_fixes(tmp_path, clean_kart):
    cells = _cells("strong")
    spec = cells["utc-ms"]
    jammed = tmp_path / "strong.mcap"
    impair_stage(clean_kart, jammed, spec.impairments, spec.seed, lambda f: None)
    res = {}
    for mode in ("scalar", "tc", "utc", "utc-ms"):
        run = cells[mode].model_copy(update={"scenario": None, "recording": str(jammed), "impairments": [],
                                             "base_dir": None})
        res[mode] = run_spec(run, tmp_path / mode)
    window = spec.score["window_s"]
    sc = res["scalar"].metrics
    assert sc["n_valid"] == 0 and sc["n_expected"] == window[1] - window[0]
    t0_gps_s = json.loads((res["utc-ms"].run_dir / "metrics.json").read_text())["t0_gps_s"]
    for mode in ("tc", "utc"):  # free-inertial coasting is not counted as a fix
        m = res[mode].metrics
        assert m["n_valid"] <= 1 and m["n_expected"] == window[1] - window[0]
        fixes = read_result_topic(res[mode].files["result_mcap"], "/rx/fix")
        late = [f for f in fixes if f["t_gps_s"] - t0_gps_s >= window[0] + 2]
        assert late and all(not f["valid"] and "inertial coasting" in f["reason"] for f in late)
    m = res["utc-ms"].metrics
    assert m["availability_pct"] == 100.0 and m["hpe_p95_m"] <= 20.0
    # the C/N0 drop, measured on the vector channels' own log (they keep reporting through the jammer)
    drop = _cn0_drop_db(res["utc-ms"].files["result_mcap"], t0_gps_s, spec.impairments[0]["start_s"])
    assert -23.0 <= drop <= -17.0
