"""Receiver C/N0 against synthesized truth from 30 to 50 dB-Hz (one PRN per level, the others at
36 dB-Hz), hot start: the 30 dB-Hz satellite is found by the long search of predicted-visible
satellites, and every level is read after bit sync (NWPR on bit-aligned 20-ms groups). The
reference is the truth after the front-end filter (cn0_filtered_dbhz: the configured antenna level
less the filter's 0.23 dB), which is what a correlator can measure."""

from pathlib import Path

import numpy as np
import pytest

from replaybench.core.sensors import truth_cn0_filtered_dbhz
from replaybench.pipeline.results import read_result_channels
from replaybench.pipeline.run import load_run_file, run_spec
from replaybench.store import open_recording

REPO = Path(__file__).resolve().parents[2]
# PRN → C/N0 [dB-Hz]; all above 20° at the demo time
LEVELS = {13: 30.0, 14: 35.0, 15: 40.0, 24: 45.0, 30: 50.0}
SETTLE_S = 5.0  # acquisition (≤ 0.5 s) and bit sync (~3 s at 30 dB-Hz) before the check


@pytest.mark.slow
def test_receiver_cn0_against_filtered_truth(tmp_path):
    base = load_run_file(REPO / "scenarios" / "demo-static.yaml")
    sc = dict(base.scenario)
    sc["signals"] = dict(sc["signals"], cn0_dbhz=36.0, cn0_overrides_dbhz=LEVELS)
    sc["nav"] = str(REPO / "scenarios" / "data" / "brdc0010.22n")
    spec = base.model_copy(update={"scenario": sc, "duration_s": 12.0,
                                   "receiver": {"mode": "scalar", "start": "hot", "n_channels": 12}})
    res = run_spec(spec, tmp_path / "run")
    ch = read_result_channels(res.files["result_mcap"])
    with open_recording(res.files["recording_mcap"]) as rec:
        truth = rec.read_sensor("/gnss/truth")
    late = ch["t_gps_s"] > ch["t_gps_s"].min() + SETTLE_S
    for prn, level in LEVELS.items():
        m = (ch["prn"] == prn) & late & np.isfinite(ch["cn0_dbhz"])
        assert m.sum() >= 5, f"PRN {prn} ({level} dB-Hz) not tracked"
        t = truth[truth["prn"] == prn]
        assert np.allclose(t["cn0_dbhz"], level)
        want = truth_cn0_filtered_dbhz(t)
        assert want is not None and np.ptp(want) == 0.0 and 0.1 < level - want[0] < 0.4
        est = float(np.mean(ch["cn0_dbhz"][m]))
        err = est - float(want[0])
        print(f"PRN {prn}: antenna {level} dB-Hz, after the filter {want[0]:.2f}, estimate {est:.2f} "
              f"({err:+.2f} dB; {est - level:+.2f} dB against the antenna)")
        # seeds 7–10 measured −0.74…−0.19 dB (the estimator reads low; docs/receiver.md)
        assert -0.9 < err < 0.3, f"PRN {prn} at {want[0]:.2f} dB-Hz: estimate off by {err:+.2f} dB"
