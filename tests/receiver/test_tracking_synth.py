"""Tracking kept down to 25 dB-Hz with a 15 Hz PLL on synthesized IQ (REFERENCE.md: PLL thermal
jitter 15° at 26.6 dB-Hz for Bn = 15 Hz, T = 1 ms; 3σ ≤ 45° rule of thumb).

Two scenarios that differ only in PRN 13's C/N0 (40 and 25 dB-Hz; same seed, so the same noise,
clock and geometry) are spliced at ``DROP_S``: the receiver acquires and bit-synchronises PRN 13
at 40 dB-Hz, then the signal fades to 25 dB-Hz. The channel must stay in 20-ms tracking with the
carrier frequency and the code on the synthesized truth."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from replaybench.core.frames import geodetic_to_ecef
from replaybench.core.records import IqBlock
from replaybench.pipeline.synthesize import build_generator
from replaybench.receiver.config import ReceiverConfig, TrackingConfig
from replaybench.receiver.scalar import ScalarReceiver
from replaybench.synth.scenario import parse_scenario

REPO = Path(__file__).resolve().parents[2]
PRN, REF_PRN = 13, 15  # weak satellite, strong reference (both high at the demo time)
DROP_S, DURATION_S = 3.0, 9.0
CHIP_M = 293.05


def _generator(cn0_13_dbhz: float):
    data = yaml.safe_load((REPO / "scenarios" / "demo-static.yaml").read_text())
    data.pop("sensors", None)
    data["frontend"] = dict(data["frontend"], sample_format="cf32")
    levels = {PRN: cn0_13_dbhz, REF_PRN: 45.0}
    data["signals"] = dict(data["signals"], cn0_dbhz=40.0, cn0_overrides_dbhz=levels)
    scenario = parse_scenario(data, "test", duration_s=DURATION_S)
    gen, _, nav, _ = build_generator(scenario, REPO / "scenarios")
    return gen, nav, scenario


def _spliced_blocks():
    strong, nav, scenario = _generator(40.0)
    weak, _, _ = _generator(25.0)
    fs = scenario.frontend.sample_rate_hz
    truth = []
    blocks = []
    for b in range(strong.n_blocks):
        blk = (strong if b * strong.block_samples < DROP_S * fs else weak).block(b)
        truth.append(blk.truth)
        t_ns = scenario.start_gps_ns + round(blk.first_sample / fs * 1e9)
        blocks.append(IqBlock(blk.raw.view(np.complex64), t_ns, blk.first_sample, fs))
    return blocks, np.concatenate(truth), nav, scenario


@pytest.fixture(scope="module")
def run():
    blocks, truth, nav, scenario = _spliced_blocks()
    approx = geodetic_to_ecef(*scenario.trajectory.position)
    cfg = ReceiverConfig(start="hot", tracking=TrackingConfig(pll_bw_hz=15.0))
    rx = ScalarReceiver(cfg, blocks[0].sample_rate_hz, nav=nav, approx_ecef_m=approx)
    epochs = [ep for blk in blocks for ep in rx.process_block(blk)]
    return epochs, truth, scenario.start_gps_ns / 1e9


def _truth_at(truth, prn, field, t):
    rows = truth[truth["prn"] == prn]
    return np.interp(t, rows["t_gps_s"], rows[field])


def test_tracking_kept_at_25_dbhz_with_a_15_hz_pll(run):
    epochs, truth, t0 = run
    weak = [ep for ep in epochs if ep.t_gps_s - t0 > DROP_S + 0.5]
    assert len(weak) >= 5
    assert np.allclose(_truth_at(truth, PRN, "cn0_dbhz", weak[-1].t_gps_s), 25.0)
    slip_ref = None
    for ep in weak:
        st = {c.prn: c for c in ep.channels}
        assert PRN in st, f"PRN {PRN} dropped at {ep.t_gps_s - t0:.1f} s"
        ch = st[PRN]
        assert ch.mode == "TRACK_BIT" and ch.bit_sync
        # against the truth after the front-end filter (what a correlator can measure)
        assert ch.cn0_dbhz == pytest.approx(_truth_at(truth, PRN, "cn0_filtered_dbhz", ep.t_gps_s), abs=2.0)
        # the carrier NCO stays near the truth (a 20-ms Costas false lock sits at ±25 Hz)
        assert abs(ch.doppler_hz - _truth_at(truth, PRN, "doppler_hz", ep.t_gps_s)) < 10.0
        obs = {o.prn: o for o in ep.observations}
        # carrier phase: no cycle slip. Single difference to the strong satellite against the truth
        # (RINEX sign: L grows with range, the truth is −f·Φ/c), constant up to phase noise
        sd = _single_difference(obs, truth, "carrier_phase_cycles", ep.t_gps_s, sign=1.0)
        slip_ref = sd if slip_ref is None else slip_ref
        assert abs(sd - slip_ref) < 0.25, f"slip of {sd - slip_ref:+.2f} cycles at {ep.t_gps_s - t0:.1f} s"
        # code: the pseudorange single difference matches the truth (the receiver clock cancels)
        # within 0.15 chip (DLL 0.5 Hz, T = 20 ms: σ ≈ 10 m at 25 dB-Hz); a code slip is ≥ 1 chip
        assert abs(_single_difference(obs, truth, "range_m", ep.t_gps_s, sign=-1.0)) < 0.15 * CHIP_M


def _single_difference(obs, truth, field, t, sign):
    """(measured + sign·truth) of PRN minus the same for REF_PRN; the pseudorange for range_m,
    the carrier phase for carrier_phase_cycles."""
    attr = "pseudorange_m" if field == "range_m" else "carrier_phase_cycles"
    a = getattr(obs[PRN], attr) + sign * _truth_at(truth, PRN, field, t)
    b = getattr(obs[REF_PRN], attr) + sign * _truth_at(truth, REF_PRN, field, t)
    return a - b
