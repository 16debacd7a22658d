"""Independent check: GNSS-SDR (Debian gnss-sdr) positions itself on a synthesized recording.

Open-sky static scenario, 90 s at 4 Msps ci8, Klobuchar + Saastamoinen in the synthesis and
PVT.iono_model=Broadcast / PVT.trop_model=Saastamoinen in GNSS-SDR (see bench/gnss_sdr_synth.py).
Fixes exist only if GNSS-SDR decoded the LNAV ephemeris from the signal."""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

pytestmark = [
    pytest.mark.slow,
    pytest.mark.gnss_sdr,
    pytest.mark.skipif(shutil.which("gnss-sdr") is None, reason="gnss-sdr is not installed"),
]


def _bench():
    spec = importlib.util.spec_from_file_location("gnss_sdr_synth", REPO / "bench" / "gnss_sdr_synth.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_gnss_sdr_fixes_within_3m_of_synthesized_truth(tmp_path):
    # GNSS-SDR is not deterministic on identical input (its flowgraph threads decide which epoch
    # the PVT starts from): 6 runs of this file gave HPE95 1.53-3.05 m and first fixes at 37-43 s.
    # A second run is taken only when the first misses; both results are in the failure message.
    bench, runs = _bench(), []
    for attempt in range(2):
        work = tmp_path / f"run{attempt}"
        work.mkdir()
        res = bench.crosscheck(90.0, work)
        runs.append(res)
        assert res["n_fixes"] >= 20, f"GNSS-SDR produced only {res['n_fixes']} fixes (ephemeris not decoded?)"
        assert res["ttff_s"] < 70.0
        if res["hpe95_m"] <= 3.0:
            break
    assert runs[-1]["hpe95_m"] <= 3.0, [r["hpe95_m"] for r in runs]
