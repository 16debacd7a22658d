"""Vector tracking and filter consistency on one synthesized IQ recording of the open-sky kart
(40 s, hot start, seed of the scenario), shared by the tests of this module:

- the code and carrier frequencies a channel's loop estimates are less noisy in ``utc`` (vector
  commands from the INS/EKF) than in ``scalar`` tracking (DLL with carrier aiding, PLL frequency
  integrator), each detrended against the synthesized truth (geometric Doppler of /gnss/truth)
  and a quadratic;
- the position NEES of ``tc`` against /reference is inside the 95 % χ² bounds;
- the phase-error variance measured on each vector channel's 1-ms Costas outputs
  (``vector.phase_variance_source: loop``) is the thermal value at its C/N0 and excludes no clean
  channel, while the total variance of its 20-ms outputs is dominated by the synthesized TCXO's
  phase noise, common to every channel."""

from pathlib import Path

import numpy as np
import pytest
from scipy.stats import chi2

from replaybench.core.constants import C_MPS, CA_CHIP_RATE_HZ, F_L1_HZ
from replaybench.gnss.rinex import parse_nav
from replaybench.kernels import track_kernels as tk
from replaybench.pipeline.run import load_run_file
from replaybench.pipeline.stages import synth_stage
from replaybench.receiver.config import ReceiverConfig
from replaybench.receiver.fusion.coupled import sensor_batches
from replaybench.receiver.fusion.vector import measured_loop_phase_variance_rad2, pll_phase_variance_rad2
from replaybench.receiver.registry import make_receiver
from replaybench.store import open_recording

REPO = Path(__file__).resolve().parents[3]
DURATION_S = 40.0
SETTLE_S = 2.0  # after the vector hand-over, before the statistics start [s]


@pytest.fixture(scope="module")
def kart_recording(tmp_path_factory) -> Path:
    spec = load_run_file(REPO / "scenarios" / "open-sky-kart.yaml")
    spec = spec.model_copy(update={"duration_s": DURATION_S})
    out = tmp_path_factory.mktemp("kart") / "kart.mcap"
    synth_stage(spec, out, lambda f: None)
    return out


def _replay(path: Path, mode: str, on_block, cfg: ReceiverConfig | None = None):
    """Run ``mode`` over the recording block by block; ``on_block(rx, t_end_gps_s, epochs)``."""
    with open_recording(path) as rec:
        ref = rec.read_sensor("/reference")
        topics = {t: rec.read_sensor(t) for t in ("/imu", "/odometer", "/visual")}
        info = rec.bands["L1"]
        rx = make_receiver(
            mode, cfg or ReceiverConfig(start="hot"), sample_rate_hz=info.sample_rate_hz,
            if_freq_hz=info.if_freq_hz, nav=parse_nav(rec.nav_text()),
            approx_ecef_m=np.array([ref["x_m"][0], ref["y_m"][0], ref["z_m"][0]]),
            sensors=sensor_batches(topics),
        )
        for blk in rec.iter_blocks("L1"):
            eps = rx.process_block(blk)
            on_block(rx, blk.t_gps_ns * 1e-9 + blk.samples.size / info.sample_rate_hz, eps)
    return rx


def _loop_frequencies(path: Path, mode: str, prn: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(t, code frequency [chip/s], carrier Doppler [Hz], vector hand-over time) of ``prn``'s loop at
    every block end: scalar → code NCO and PLL frequency integrator; utc → the vector commands."""
    rows = []

    def grab(rx, t, _eps):
        sc = getattr(rx, "scalar", rx)
        idx = next((i for i, ch in enumerate(sc.channels) if ch.prn == prn and ch.active), None)
        if idx is None:
            return
        vc = getattr(rx, "vch", {}).get(prn)
        if vc is not None and vc.cmd is not None:
            rows.append((t, vc.cmd.code_freq_hz, vc.cmd.carrier_freq_hz, 1.0))
        else:
            rows.append((t, sc.states[idx, tk.S_CODE_FREQ], sc.states[idx, tk.S_X2], 0.0))

    rx = _replay(path, mode, grab)
    a = np.array(rows)
    return a[:, 0], a[:, 1], a[:, 2], float(getattr(rx, "t_engaged_s", np.nan))


def _geometric_doppler(path: Path, prn: int):
    """(t, Doppler [Hz]) of the geometry alone: −(d range / dt)/λ from /gnss/truth. The truth's own
    Doppler column also carries the synthesized oscillator's frequency jitter (about 2 Hz rms at
    10 Hz), common to every channel, which neither loop should be judged on."""
    with open_recording(path) as rec:
        tr = rec.read_sensor("/gnss/truth")
    m = tr["prn"] == prn
    t = tr["t_gps_s"][m]
    return t, -np.gradient(tr["range_m"][m], t) * F_L1_HZ / C_MPS


def _detrended_var(t: np.ndarray, x: np.ndarray) -> float:
    """Variance after removing a quadratic in time (the receiver clock drift and its wander)."""
    tt = t - t.mean()
    return float(np.var(x - np.polyval(np.polyfit(tt, x, 2), tt)))


@pytest.fixture(scope="module")
def loop_stats(kart_recording):
    prn = 13  # high satellite, tracked from the start in both modes
    t_tr, f_tr = _geometric_doppler(kart_recording, prn)
    out = {}
    runs = {m: _loop_frequencies(kart_recording, m, prn) for m in ("utc", "scalar")}
    t_start = runs["utc"][3] + SETTLE_S
    for mode, (t, code, carr, _) in runs.items():
        keep = t >= t_start
        truth = np.interp(t[keep], t_tr, f_tr)
        code_truth = CA_CHIP_RATE_HZ * (1.0 + truth / F_L1_HZ)
        out[mode] = {
            "n": int(keep.sum()),
            "code_var": _detrended_var(t[keep], code[keep] - code_truth),
            "carrier_var": _detrended_var(t[keep], carr[keep] - truth),
        }
    out["engaged_s"] = runs["utc"][3]
    return out


@pytest.mark.slow
def test_vector_tracking_lowers_code_and_carrier_frequency_noise(loop_stats):
    utc, sc = loop_stats["utc"], loop_stats["scalar"]
    assert np.isfinite(loop_stats["engaged_s"]) and utc["n"] >= 100 and sc["n"] >= 100
    assert utc["code_var"] < 0.5 * sc["code_var"]
    assert utc["carrier_var"] < sc["carrier_var"]


@pytest.mark.slow
def test_tc_position_nees_is_inside_the_95_percent_chi_square_bounds(kart_recording):
    """Time-averaged NEES of the 3 position states over the epochs after initialisation (+1 s):
    N·mean ~ χ²(3N) for a consistent filter, two-sided 95 % bounds."""
    with open_recording(kart_recording) as rec:
        ref = rec.read_sensor("/reference")
    nees = []

    def grab(rx, _t, eps):
        for ep in eps:
            if not (rx.nav.initialised and ep.fix.valid) or rx.n_fused < 2:
                continue
            i = int(np.argmin(np.abs(ref["t_gps_s"] - ep.t_gps_s)))
            if abs(ref["t_gps_s"][i] - ep.t_gps_s) > 0.06:
                continue
            e = np.array([ref["x_m"][i], ref["y_m"][i], ref["z_m"][i]]) - ep.fix.ecef_m
            nees.append(float(e @ np.linalg.solve(rx.nav.position_covariance_m2(), e)))

    _replay(kart_recording, "tc", grab)
    n = len(nees)
    lo, hi = chi2.ppf([0.025, 0.975], 3 * n) / n
    assert n >= 20
    assert lo <= float(np.mean(nees)) <= hi, (np.mean(nees), lo, hi)


@pytest.mark.slow
def test_measured_phase_variance_is_thermal_and_keeps_every_clean_channel(kart_recording):
    """``loop`` source on the clean kart, at every block end from hand-over + 1 s: no vector channel
    excluded, each channel's measured variance within 25 % of (B_n/c)(1 + 1/(2Tc)) at its C/N0
    (B_n = vector.pll_bw_hz, 15 Hz, T = 1 ms: the threshold's loop), and the total variance of its
    20-ms Costas outputs (``loop-total``, channel PLL B_n 10 Hz) at least 5 times larger (receiver
    oscillator phase noise, not the channel)."""
    rows = []

    def grab(rx, t, _eps):
        if not np.isfinite(rx.t_engaged_s) or t < rx.t_engaged_s + 1.0:
            return
        for vc in rx.vch.values():
            v = rx._phase_var(vc, 0.02)  # noqa: SLF001 - the value the tracker was given
            if v is None or vc.cmd is None:
                continue
            ch = rx.scalar.channels[vc.index]
            total = measured_loop_phase_variance_rad2(np.fromiter(vc.phase_errs, float), 10.0, 0.02)
            rows.append((ch.prn, v, float(pll_phase_variance_rad2(ch.cn0_dbhz, 15.0, 1e-3)), total,
                         vc.cmd.excluded))

    cfg = ReceiverConfig(start="hot", fusion={"vector": {"phase_variance_source": "loop"}})
    rx = _replay(kart_recording, "utc", grab, cfg)
    assert rx._loop_bw_hz == 10.0 and rx._ref_bw_hz == 15.0  # noqa: SLF001 - the B_n used above
    a = np.array(rows)
    assert len(np.unique(a[:, 0])) >= 6 and a.shape[0] >= 500
    assert not a[:, 4].any()
    for prn in np.unique(a[:, 0]):
        m = a[:, 0] == prn
        assert np.median(a[m, 1]) == pytest.approx(np.median(a[m, 2]), rel=0.25), prn
        assert np.median(a[m, 3]) > 5.0 * np.median(a[m, 1]), prn
