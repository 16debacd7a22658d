"""The clean open-sky kart cells of scenarios/campaigns/fusion-must-show.yaml (issue 6): every mode
keeps a fix at every epoch after the hot-start first fix, and the tightly coupled filter's HPE95
over the scored window (after the alignment and heading initialisation) is not above GNSS-only's."""

import json
from pathlib import Path

import numpy as np
import pytest

from replaybench.campaign.planner import plan_campaign
from replaybench.campaign.spec import load_campaign
from replaybench.pipeline.results import read_result_topic
from replaybench.pipeline.run import run_spec
from replaybench.pipeline.stages import synth_stage

REPO = Path(__file__).resolve().parents[3]
CAMPAIGN = REPO / "scenarios" / "campaigns" / "fusion-must-show.yaml"
MODES = ("scalar", "tc", "tc-ms", "utc", "utc-ms")


@pytest.mark.slow
def test_kart_every_mode_available_and_tc_not_worse_than_scalar(tmp_path):
    cells = plan_campaign(load_campaign(CAMPAIGN), CAMPAIGN.parent, [REPO / "scenarios"])
    kart = {c.axes["receiver"]: c.spec for c in cells if c.axes["source"] == "open-sky-kart"}
    assert set(kart) == set(MODES)
    clean = tmp_path / "kart.mcap"
    synth_stage(kart["scalar"], clean, lambda f: None)
    metrics = {}
    window = kart["scalar"].score["window_s"]
    for mode in MODES:
        run = kart[mode].model_copy(update={"scenario": None, "recording": str(clean), "base_dir": None})
        res = run_spec(run, tmp_path / mode)
        m = metrics[mode] = res.metrics
        assert m["n_expected"] == window[1] - window[0], mode
        assert m["availability_pct"] == 100.0, mode
        # over the whole run: the first fix at the first 1-Hz epoch after the start (hot start), then
        # a valid fix at every epoch to the end
        t0_gps_s = json.loads((res.run_dir / "metrics.json").read_text())["t0_gps_s"]
        t = np.array([f["t_gps_s"] - t0_gps_s for f in read_result_topic(res.files["result_mcap"], "/rx/fix")
                      if f["valid"]])
        assert t[0] <= 1.01, mode
        assert np.all(np.diff(t) < 1.01) and t[-1] >= 58.99 and t.size >= 59, mode
    assert metrics["tc"]["hpe_p95_m"] <= metrics["scalar"]["hpe_p95_m"]
