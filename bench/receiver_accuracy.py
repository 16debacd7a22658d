"""Scalar receiver accuracy against synthesized truth, per C/N0: pseudorange error RMS (next to the
closed-form DLL thermal noise), C/N0 estimate and bias, lock fraction.

    .venv/bin/python bench/receiver_accuracy.py [--duration 60] [--seed 5] [--settle 10]
                                                [--workdir bench-out/receiver_accuracy]

Scenario: static open sky (Torino, 2022-01-01 12:00 GPS, 4 Msps ci8, 2.5 MHz front end), one PRN
per level (``LEVELS``, C/N0 fixed at every elevation) and the other satellites at 36 dB-Hz. The
receiver clock has no TCXO noise (bias + drift only), so the truth pseudorange of every satellite
is known: P(τ) = range_m(τ) + c·dt_rx(τ), dt_rx = bias_s + drift_ppm·1e-6·τ, τ the sample's time
stamp since the start (docs/synthesis.md). The receiver (hot start) steers its clock after each
fix; that steering, c·(t_rx − stamp), is the same for every satellite and is removed exactly. So
the error printed is the pseudorange error itself (raw code pseudoranges, not carrier smoothed),
not a residual after a per-epoch common-mode fit.

C/N0 reference: /gnss/truth ``cn0_filtered_dbhz``, the antenna level (``C/N0 ant``) less the
front-end filter's loss for a correlator (0.23 dB at 2.5 MHz); the bias and the closed-form σ use
it. A recording without that column (older files) falls back to the antenna value.

Closed form (REFERENCE.md, early-minus-late power DLL, wide front end):
σ² [chip²] = (Bn·D/(2c))·[1 + 2/((2 − D)·T·c)], c = C/N0 linear. Printed for the receiver's DLL
after bit sync (``tracking.dll_bw_narrow_hz``, ``early_late_chips``, ``coherent_ms_after_bitsync``)
and for REFERENCE.md's Bn = 1 Hz, D = 1, T = 1 ms. Every figure printed is measured by this run."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from replaybench.core.constants import C_MPS  # noqa: E402
from replaybench.core.frames import geodetic_to_ecef  # noqa: E402
from replaybench.core.sensors import truth_cn0_filtered_dbhz  # noqa: E402
from replaybench.gnss.rinex import parse_nav  # noqa: E402
from replaybench.pipeline.synthesize import synthesize_file  # noqa: E402
from replaybench.receiver.config import ReceiverConfig  # noqa: E402
from replaybench.receiver.scalar import ScalarReceiver  # noqa: E402
from replaybench.store import open_recording  # noqa: E402

LEVELS = {13: 30.0, 14: 35.0, 15: 40.0, 24: 45.0, 30: 50.0}  # PRN → C/N0 [dB-Hz], all above 20°
POSITION = (45.0625, 7.6622, 250.0)
CLOCK = {"bias_s": 1.0e-4, "drift_ppm": 0.05, "h0": 0.0, "h_2": 0.0}
CHIP_M = C_MPS / 1.023e6
MAX_ERR_M = 1000.0  # beyond this an observation has a wrong integer millisecond: counted apart

SCENARIO = """\
name: bench-receiver-accuracy
seed: {seed}
duration_s: {duration}
start_gps: 2022-01-01T12:00:00
nav: {nav}
frontend: {{sample_rate_hz: 4.0e6, if_freq_hz: 0.0, bandwidth_hz: 2.5e6, sample_format: ci8}}
trajectory: {{type: static, position: [{lat}, {lon}, {h}]}}
environment: {{type: open-sky}}
signals: {{cn0_dbhz: 36, iono: true, tropo: true, elevation_mask_deg: 5, cn0_overrides_dbhz: {levels}}}
clock: {{bias_s: {bias_s}, drift_ppm: {drift_ppm}, h0: {h0}, h_2: {h_2}}}
"""


def dll_sigma_m(cn0_dbhz: float, bn_hz: float, d_chips: float, t_s: float) -> float:
    """Closed-form DLL thermal noise [m] (REFERENCE.md, early-minus-late power)."""
    c = 10.0 ** (cn0_dbhz / 10.0)
    var_chip2 = bn_hz * d_chips / (2.0 * c) * (1.0 + 2.0 / ((2.0 - d_chips) * t_s * c))
    return CHIP_M * math.sqrt(var_chip2)


def pseudorange_errors(epochs: list, truth: np.ndarray, t_first_ns: int, s0: int, fs_hz: float) -> dict:
    """PRN → (t since start [s], pseudorange error [m]) over all epochs (see the module docstring).

    ``epochs``: the receiver's EpochOutputs (with ``sample_index``); ``truth``: /gnss/truth rows;
    ``t_first_ns``/``s0``: GPS time and sample index of the recording's first sample."""
    t0_int = t_first_ns // 1_000_000_000
    t0_frac = (t_first_ns - t0_int * 1_000_000_000) / 1e9
    t_truth = truth["t_gps_s"] - t_first_ns / 1e9
    out: dict[int, list] = {}
    for ep in epochs:
        if not ep.observations or not math.isfinite(ep.sample_index):
            continue
        tau = (ep.sample_index - s0) / fs_hz  # time stamp of the receive instant since the start
        for o in ep.observations:
            steer_m = C_MPS * ((o.t_gps_s - t0_int) - (t0_frac + tau))  # receiver time − time stamp
            rows = truth["prn"] == o.prn
            rng = float(np.interp(tau, t_truth[rows], truth["range_m"][rows]))
            dt_rx = CLOCK["bias_s"] + CLOCK["drift_ppm"] * 1e-6 * tau
            err = o.pseudorange_m - steer_m - (rng + C_MPS * dt_rx)
            out.setdefault(o.prn, []).append((tau, err))
    return {p: np.array(v) for p, v in out.items()}


def _recording(args) -> Path:
    work = Path(args.workdir)
    work.mkdir(parents=True, exist_ok=True)
    levels = "{" + ", ".join(f"{p}: {v}" for p, v in LEVELS.items()) + "}"
    nav = REPO / "scenarios" / "data" / "brdc0010.22n"
    text = SCENARIO.format(seed=args.seed, duration=args.duration, nav=nav, lat=POSITION[0], lon=POSITION[1],
                           h=POSITION[2], levels=levels, **CLOCK)
    (work / "scenario.yaml").write_text(text)
    rec = work / "recording.mcap"
    t = time.perf_counter()
    synthesize_file(work / "scenario.yaml", rec)
    print(f"synthesized {args.duration:g} s in {time.perf_counter() - t:.1f} s: {rec}")
    return rec


def _run_receiver(rec_path: Path, cfg: ReceiverConfig):
    with open_recording(rec_path) as rec:
        info = rec.bands["L1"]
        nav = parse_nav(rec.nav_text())
        truth = rec.read_sensor("/gnss/truth")
        rx = ScalarReceiver(cfg, info.sample_rate_hz, info.if_freq_hz, nav=nav,
                            approx_ecef_m=geodetic_to_ecef(*POSITION))
        epochs, first = [], None
        t = time.perf_counter()
        for blk in rec.iter_blocks("L1", 0.0, None):
            first = first or (blk.t_gps_ns, blk.sample_index)
            epochs += rx.process_block(blk)
        print(f"receiver: {len(epochs)} epochs in {time.perf_counter() - t:.1f} s, summary {rx.summary()}")
    return epochs, truth, first, info.sample_rate_hz


def _channel_stats(epochs: list, prn: int, t_settle: float, t_start: float, lock_min: float):
    """(mean C/N0 estimate, lock fraction, first epoch seen [s]) of a PRN after ``t_settle``."""
    cn0, locked, n, seen = [], 0, 0, math.nan
    for ep in epochs:
        st = {c.prn: c for c in ep.channels}
        c = st.get(prn)
        if c is not None and math.isnan(seen):
            seen = ep.t_gps_s - t_start
        if ep.t_gps_s - t_start < t_settle:
            continue
        n += 1
        if c is not None and math.isfinite(c.cn0_dbhz):
            cn0.append(c.cn0_dbhz)
        if c is not None and c.mode == "TRACK_BIT" and c.pll_lock >= lock_min:
            locked += 1
    return (float(np.mean(cn0)) if cn0 else math.nan), (locked / n if n else math.nan), seen


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="signal seconds")
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--settle", type=float, default=10.0, help="seconds before statistics start")
    ap.add_argument("--workdir", default=str(REPO / "bench-out" / "receiver_accuracy"))
    args = ap.parse_args()
    cfg = ReceiverConfig(start="hot", n_channels=12)
    tr = cfg.tracking
    rec = _recording(args)
    epochs, truth, (t_first_ns, s0), fs = _run_receiver(rec, cfg)
    errs = pseudorange_errors(epochs, truth, t_first_ns, s0, fs)
    t_start = t_first_ns / 1e9
    bn, d, t_coh = tr.dll_bw_narrow_hz, tr.early_late_chips, tr.coherent_ms_after_bitsync * 1e-3
    print(f"\nDLL after bit sync: Bn = {bn:g} Hz, D = {d:g} chip, T = {t_coh * 1e3:g} ms; statistics after "
          f"{args.settle:g} s; raw code pseudoranges at {cfg.pvt.rate_hz:g} Hz")
    head = (f"{'PRN':>4} {'C/N0 ant':>8} {'C/N0':>6} {'seen s':>6} {'n':>5} {'rms m':>7} {'mean m':>7} "
            f"{'std m':>7} "
            f"{'σ DLL m':>8} {'σ ref m':>8} {'ms err':>6} {'C/N0 est':>8} {'bias dB':>7} {'lock':>6}")
    print(head)
    print("-" * len(head))
    for prn in sorted(LEVELS, key=LEVELS.get):
        rows = truth[truth["prn"] == prn]
        level_ant = float(np.nanmean(rows["cn0_dbhz"]))
        filtered = truth_cn0_filtered_dbhz(rows)
        level_true = float(np.nanmean(filtered)) if filtered is not None else level_ant
        cn0_est, lock, seen = _channel_stats(epochs, prn, args.settle, t_start, tr.pll_lock_min)
        e = errs.get(prn, np.zeros((0, 2)))
        e = e[e[:, 0] >= args.settle] if e.size else e
        bad = int(np.sum(np.abs(e[:, 1]) > MAX_ERR_M)) if e.size else 0
        good = e[np.abs(e[:, 1]) <= MAX_ERR_M, 1] if e.size else np.zeros(0)
        rms = float(np.sqrt(np.mean(good**2))) if good.size else math.nan
        mean = float(np.mean(good)) if good.size else math.nan
        std = float(np.std(good)) if good.size else math.nan
        sig_rx, sig_ref = dll_sigma_m(level_true, bn, d, t_coh), dll_sigma_m(level_true, 1.0, 1.0, 1e-3)
        bias = cn0_est - level_true
        print(f"{prn:>4} {level_ant:>8.1f} {level_true:>6.2f} {seen:>6.1f} {good.size:>5} {rms:>7.2f} "
              f"{mean:>7.2f} {std:>7.2f} {sig_rx:>8.2f} {sig_ref:>8.2f} {bad:>6} {cn0_est:>8.2f} "
              f"{bias:>+7.2f} {lock:>6.1%}")
    others = [p for p in errs if p not in LEVELS]
    if others:
        allo = np.concatenate([errs[p][errs[p][:, 0] >= args.settle, 1] for p in others])
        allo = allo[np.abs(allo) <= MAX_ERR_M]
        print(f"other satellites ({len(others)}, 36 dB-Hz at zenith): rms {np.sqrt(np.mean(allo**2)):.2f} m, "
              f"mean {np.mean(allo):+.2f} m, {allo.size} observations")
    print("C/N0 ant: truth at the antenna; C/N0: after the front-end filter (bias and σ use it);\n"
          "σ DLL: closed form for the receiver's DLL; σ ref: REFERENCE.md's Bn = 1 Hz, D = 1, T = 1 ms;\n"
          "seen s: first epoch listing the PRN; ms err: off by > 1 km; "
          "lock: epochs in TRACK_BIT with cos 2Δφ ≥ pll_lock_min")


if __name__ == "__main__":
    main()
