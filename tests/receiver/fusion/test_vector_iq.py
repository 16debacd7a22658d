"""Vector tracking on IQ (``utc`` / ``utc-ms``): the NCO hand-over arithmetic, the frequency
discriminator, and the kart scenario end to end (clean and with a wideband jammer)."""

import collections
import csv
import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from replaybench.core.constants import CA_CHIP_RATE_HZ, F_L1_HZ
from replaybench.core.errors import ConfigError
from replaybench.core.records import Fix, IqBlock
from replaybench.kernels import track_kernels as tk
from replaybench.pipeline.run import load_run_file, run_spec
from replaybench.receiver.config import ReceiverConfig
from replaybench.receiver.fusion.vector import (
    NcoCommand,
    VectorConfig,
    build_utc,
    differenced_phase_variance_rad2,
    pll_phase_variance_rad2,
)
from replaybench.receiver.fusion.vector_receiver import VectorChannel, VectorReceiver, carrier_error_hz
from replaybench.receiver.registry import available_modes
from replaybench.receiver.scalar import EpochOutput, ScalarReceiver

REPO = Path(__file__).resolve().parents[3]
FS = 4.0e6


def test_modes_are_registered():
    assert {"utc", "utc-ms"} <= set(available_modes())


def test_carrier_discriminator_recovers_a_frequency_and_ignores_a_bit_flip():
    f_hz, gap_s = 3.0, 0.02  # |f| < 1/(4 gap) = 12.5 Hz: inside the ATAN range
    prev = (1.0, 0.0)
    ph = 2.0 * math.pi * f_hz * gap_s
    cur = (math.cos(ph), math.sin(ph))
    assert carrier_error_hz(prev, cur, gap_s) == pytest.approx(f_hz, rel=1e-12)
    flipped = (-cur[0], -cur[1])  # a data bit between the two prompts
    assert carrier_error_hz(prev, flipped, gap_s) == pytest.approx(f_hz, rel=1e-12)
    assert carrier_error_hz(prev, (0.0, 1.0), gap_s) == 0.0  # dot = 0: no estimate


def _one_channel(doppler_hz: float) -> tuple[np.ndarray, np.ndarray]:
    st = np.zeros((1, tk.N_STATE))
    par = np.zeros((1, tk.N_PARAM))
    code_hz = CA_CHIP_RATE_HZ * (1.0 + doppler_hz / F_L1_HZ)
    st[0, tk.S_CODE_FREQ], st[0, tk.S_CARR_FREQ], st[0, tk.S_X2] = code_hz, doppler_hz + 0.7, doppler_hz
    par[0, tk.P_FS], par[0, tk.P_CHIP_HZ], par[0, tk.P_CARRIER_HZ] = FS, CA_CHIP_RATE_HZ, F_L1_HZ
    par[0, tk.P_HALF_SPACING], par[0, tk.P_ORDER], par[0, tk.P_N_COH] = 0.5, 2, 1
    par[0, tk.P_DLL_K], par[0, tk.P_BIT_OFFSET] = 2.0, -1
    return st, par


def test_commanded_nco_survives_the_kernel_loop_close():
    """After ``_apply`` the kernel's own loop update (DLL gain 0, PLL bandwidth 0) must reproduce the
    commanded code rate and Doppler: the code command is not carrier-aided Doppler."""
    st, par = _one_channel(1200.0)
    cmd = NcoCommand(CA_CHIP_RATE_HZ * (1.0 + 1234.5 / F_L1_HZ) + 0.37, 1234.5, 2.2e7, False)
    fake = SimpleNamespace(scalar=SimpleNamespace(states=st, params=par))
    vc = VectorChannel(0, 0.0)
    VectorReceiver._apply(fake, vc, cmd)
    assert st[0, tk.S_CARR_FREQ] == pytest.approx(1234.5 + 0.7)  # the PLL's proportional term is kept
    assert st[0, tk.S_X2] == 1234.5 and st[0, tk.S_CODE_FREQ] == cmd.code_freq_hz
    assert par[0, tk.P_DLL_K] == 0.0 and vc.cmd is cmd
    rng = np.random.default_rng(5)
    x = (rng.standard_normal(2 * 12_000)).astype(np.float32)  # noise: only the loop arithmetic matters
    codes = np.zeros((1, tk.extended_code(np.ones(1023)).size), np.int32)
    outs = np.zeros((1, 8, tk.N_OUT))
    counts = np.zeros(1, np.int64)
    par[0, tk.P_W0P] = 0.0  # no PLL: the carrier must sit at the commanded Doppler after a close
    tk.track_channels(x, 0, codes, st, par, outs, counts)
    assert counts[0] >= 2 and np.isfinite(outs[0, 0, tk.O_DLL_ERR])  # loops closed at least once
    assert st[0, tk.S_CARR_FREQ] == pytest.approx(1234.5, abs=1e-9)
    assert st[0, tk.S_CODE_FREQ] == pytest.approx(cmd.code_freq_hz, abs=1e-6)


def _prompts(rng, cn0_dbhz: float, n: int, walk_rad2ps: float = 0.0) -> np.ndarray:
    """Kernel rows whose 1-ms prompts carry a unit carrier with ±1 data bits (20 ms), complex
    white noise at ``cn0_dbhz`` (SNR T·c per component pair) and an optional phase random walk."""
    c = 10.0 ** (cn0_dbhz / 10.0)
    sigma = np.sqrt(1.0 / (2.0 * 1e-3 * c))
    phase = np.cumsum(rng.normal(0.0, np.sqrt(walk_rad2ps * 1e-3), n)) + 0.3
    bits = rng.choice([-1.0, 1.0], n // 20 + 1).repeat(20)[:n]
    z = bits * np.exp(1j * phase) + sigma * (rng.standard_normal(n) + 1j * rng.standard_normal(n))
    rows = np.zeros((n, tk.N_OUT))
    rows[:, tk.O_PI], rows[:, tk.O_PQ] = z.real, z.imag
    return rows


def test_one_ms_costas_noise_gives_the_thermal_jitter_and_crosses_the_threshold_at_35_dbhz():
    """``loop`` source on synthetic prompts (data bits, the synthesized TCXO's phase walk
    q = 0.98 rad²/s): the measured variance of the 15-Hz, 1-ms reference loop is the thermal formula
    within 5 % from 35 dB-Hz up, and it is above the 35 dB-Hz threshold below 34 dB-Hz."""
    rng = np.random.default_rng(8)
    threshold = VectorConfig().phase_variance_threshold_rad2()
    measured = {}
    for cn0 in (25.0, 30.0, 34.0, 35.0, 40.0, 45.0):
        vc = VectorChannel(0, 0.0, phase_diffs=collections.deque(maxlen=100_000))
        rows = _prompts(rng, cn0, 60_000, walk_rad2ps=0.98)
        for k in range(0, rows.shape[0], 20):  # one grid step at a time, as in _residual
            VectorReceiver._push_phase_diffs(vc, rows[k:k + 20])
        assert len(vc.phase_diffs) == rows.shape[0] - 1
        measured[cn0] = differenced_phase_variance_rad2(np.fromiter(vc.phase_diffs, float), 15.0, 1e-3)
        if cn0 >= 35.0:
            assert measured[cn0] == pytest.approx(float(pll_phase_variance_rad2(cn0, 15.0, 1e-3)), rel=0.05)
    assert measured[34.0] > threshold > measured[35.0] * 0.9
    assert measured[25.0] > measured[30.0] > measured[34.0] > threshold


def test_period_must_match_the_coherent_integration():
    cfg = ReceiverConfig.model_validate({"tracking": {"coherent_ms_after_bitsync": 10}})
    scalar = ScalarReceiver(cfg, FS)
    with pytest.raises(ConfigError, match="coherent_ms_after_bitsync"):
        VectorReceiver(scalar, build_utc({}, {}), period_ms=20)


def _epoch_at(t_gps_s: float, sample_index: float) -> EpochOutput:
    """A scalar receiver's output epoch with a valid fix at rest and its receive-instant sample."""
    fix = Fix(t_gps_s, np.array([4.0e6, 3.0e6, 3.9e6]), np.zeros(3), 0.0, 0.0, 6, True)
    return EpochOutput(t_gps_s, fix, "", [], [], sample_index)


def test_vector_receiver_epochs_keep_the_sample_index_of_the_scalar_epoch():
    """Both phases put the scalar epoch's receive-instant sample index on their own output (it places
    the observations against the truth, bench/receiver_accuracy.py): the wrapped receiver's epochs
    are stubbed, the fused fix of phase 2 comes from a stub tracker (no hand-over needed)."""
    scalar = ScalarReceiver(ReceiverConfig(), FS)
    rx = VectorReceiver(scalar, build_utc({}, {}))
    scalar.process_block = lambda block: [_epoch_at(100.0, 12_345.25)]
    (ep,) = rx.process_block(IqBlock(np.zeros(1000, np.complex64), 0, 0, FS))  # phase 1: scalar + TC
    assert rx.vt is None and ep.fix.valid and ep.sample_index == 12_345.25
    vector_fix = Fix(100.02, np.array([4.0e6, 3.0e6, 3.9e6]), np.zeros(3), 0.0, 0.0, 6, True)
    rx.vt = SimpleNamespace(fix=lambda t_gps_s: vector_fix)
    scalar.process_block = lambda block: [_epoch_at(100.02, 92_345.25)]
    (ep,) = rx.process_block(IqBlock(np.zeros(1000, np.complex64), 20_000_000, 80_000, FS))  # phase 2
    assert ep.fix is vector_fix and ep.sample_index == 92_345.25


def _kart(tmp_path, mode: str, impairments=(), **receiver):
    spec = load_run_file(REPO / "scenarios" / "open-sky-kart.yaml")
    upd = {"duration_s": 30.0, "receiver": {"mode": mode, "start": "hot", **receiver}}
    if impairments:
        upd["impairments"] = list(impairments)
    spec = spec.model_copy(update=upd)
    res = run_spec(spec, tmp_path / mode, keep_recording=False)
    summary = json.loads((res.run_dir / "metrics.json").read_text())["receiver_summary"]
    return res, summary


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["utc", "utc-ms"])
def test_vector_modes_on_the_kart(tmp_path, mode):
    res, summary = _kart(tmp_path, mode)
    m = res.metrics
    assert m["availability_after_first_fix_pct"] == 100.0 and m["n_scored"] >= 28
    assert m["hpe_p95_m"] < 3.0
    # the vector loop really ran: engaged mid-run on all tracked satellites, 50 Hz steps after that
    assert len(summary["vector_channels"]) >= 6
    assert set(summary["vector_channels"]) == set(summary["tracked_prns"])
    assert math.isfinite(summary["vector_engaged_t_gps_s"]) and summary["vector_steps"] >= 5 * 50
    assert summary["valid_fixes"] == m["n_valid"]


@pytest.mark.slow
def test_utc_ms_keeps_fixes_through_wideband_jamming(tmp_path):
    jam = {"type": "wideband", "jn_db": 20.0, "bandwidth_hz": 2.0e6, "start_s": 15.0, "end_s": 25.0}
    # the WLS mask at the vector exclusion level, as in the jamming ladder: with the default 25 dB-Hz
    # the 49 dB-Hz kart keeps WLS fixes at 26-29 dB-Hz under this jammer
    res, summary = _kart(tmp_path, "utc-ms", [jam], pvt={"cn0_mask_dbhz": 35.0})
    m = res.metrics
    assert m["availability_after_first_fix_pct"] == 100.0
    with (res.run_dir / "epochs.csv").open() as f:
        rows = list(csv.DictReader(f))
    t0 = json.loads((res.run_dir / "metrics.json").read_text())["t0_gps_s"]
    jammed = [float(r["hpe_m"]) for r in rows if 15.5 <= float(r["t_gps_s"]) - t0 <= 25.0]
    assert len(jammed) >= 9 and max(jammed) < 20.0
    # the jammer is strong enough that WLS on the same channels has no fix (C/N0 below the masks) ...
    assert summary["scalar_valid_fixes"] <= summary["epochs"] - 5
    assert summary["valid_fixes"] >= summary["epochs"] - 2
    # ... while the vector channels coast through it: no channel is lost and re-acquired
    assert summary["vector_engaged_t_gps_s"] - t0 < 15.0
    assert len(summary["tracked_prns"]) >= 6
    assert set(summary["vector_channels"]) == set(summary["tracked_prns"])
