"""Phase noise of the vector-tracking channels on the clean open-sky kart, with the synthesizer's
TCXO white-FM noise (h0 of the scenario, 2e-20) and without it (h0 = 0, nothing else changed).

Usage: .venv/bin/python bench/vector_phase_noise.py [--duration 40] [--settle 4] [--keep DIR]

For each clock it synthesizes the kart (``scenarios/open-sky-kart.yaml``, seed 101, hot start),
replays ``utc`` with ``vector.phase_variance_source: loop`` and prints per vector channel, over the
20-ms grid points from hand-over + ``--settle`` s to the end: the C/N0, the standard deviation of the
channel's 20-ms Costas outputs atan(Q/I) beside one output's thermal value (1/(2Tc))(1 + 1/(2Tc)),
the FLL residual (incoming − commanded Doppler) beside its thermal value, the step-to-step change of
the commanded Doppler, and the ``loop`` phase-error variance beside (B_n/c)(1 + 1/(2T_d c)) at
B_n = 15 Hz, T_d = 1 ms; then the cross-channel correlation of the Costas outputs. Every number is
measured by this run (docs/fusion.md, "Measured phase-error variance on IQ")."""

from __future__ import annotations

import argparse
import copy
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from replaybench.gnss.rinex import parse_nav
from replaybench.kernels import track_kernels as tk
from replaybench.pipeline.run import load_run_file
from replaybench.pipeline.stages import synth_stage
from replaybench.receiver.config import ReceiverConfig
from replaybench.receiver.fusion.coupled import sensor_batches
from replaybench.receiver.fusion.vector import fll_single_variance_hz2, pll_phase_variance_rad2
from replaybench.receiver.registry import make_receiver
from replaybench.store import open_recording

REPO = Path(__file__).resolve().parents[1]
T_S = 0.02  # vector period = coherent interval after bit sync


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def synthesize(out: Path, duration_s: float, h0: float | None) -> Path:
    spec = load_run_file(REPO / "scenarios" / "open-sky-kart.yaml")
    scen = copy.deepcopy(spec.scenario)
    if h0 is not None:
        scen["clock"] = {**scen.get("clock", {}), "h0": h0}
    spec = spec.model_copy(update={"duration_s": duration_s, "scenario": scen})
    synth_stage(spec, out, lambda f: None)
    return out


def replay(path: Path) -> tuple[dict, float]:
    """utc over ``path``; per grid point and vector channel (t, prn, Costas outputs closed since the
    last grid point, FLL residual, C/N0, commanded Doppler, measured loop variance)."""
    rows: list[tuple] = []
    with open_recording(path) as rec:
        ref = rec.read_sensor("/reference")
        topics = {t: rec.read_sensor(t) for t in ("/imu", "/odometer", "/visual")}
        info = rec.bands["L1"]
        cfg = ReceiverConfig(start="hot", pvt={"cn0_mask_dbhz": 35},
                             fusion={"vector": {"phase_variance_source": "loop"}})
        rx = make_receiver(
            "utc", cfg, sample_rate_hz=info.sample_rate_hz, if_freq_hz=info.if_freq_hz,
            nav=parse_nav(rec.nav_text()),
            approx_ecef_m=np.array([ref["x_m"][0], ref["y_m"][0], ref["z_m"][0]]),
            sensors=sensor_batches(topics),
        )
        residual, step = rx._residual, rx._step  # noqa: SLF001 - instrumented bench

        def grab_residual(ch, vc):
            h = ch.hist
            new = h[int(np.searchsorted(h[:, tk.O_EPOCH], vc.last_epoch, side="right")):]
            costas = 2.0 * np.pi * new[~np.isnan(new[:, tk.O_PLL_ERR]), tk.O_PLL_ERR]
            r = residual(ch, vc)
            if r is not None:
                rows.append((rx._t_grid, ch.prn, costas, r.carrier_freq_error_hz, r.cn0_dbhz,
                             vc.cmd.carrier_freq_hz,
                             np.nan if r.phase_error_var_rad2 is None else r.phase_error_var_rad2))
            return r

        def grab_step(sample, first):
            rx._t_grid = rx._t_at(sample)  # noqa: SLF001
            step(sample, first)

        rx._residual, rx._step = grab_residual, grab_step
        for blk in rec.iter_blocks("L1"):
            rx.process_block(blk)
    return rows, rx.t_engaged_s


def report(label: str, rows: list[tuple], t_engaged_s: float, settle_s: float) -> None:
    keep = [r for r in rows if r[0] >= t_engaged_s + settle_s]
    prns = sorted({r[1] for r in keep})
    print(f"\n{label}: {len(keep)} channel-periods from hand-over + {settle_s:g} s (engaged at "
          f"{t_engaged_s % 86400:.1f} s of day)")
    print("| PRN | C/N0 | Costas std | thermal | FLL std | thermal | command step | loop var | formula |")
    print("|---|---|---|---|---|---|---|---|---|")
    series = {}
    for prn in prns:
        mine = [r for r in keep if r[1] == prn]
        costas = np.concatenate([r[2] for r in mine])
        fll = np.array([r[3] for r in mine])
        cn0 = float(np.median([r[4] for r in mine]))
        cmd = np.array([r[5] for r in mine])
        var = np.array([r[6] for r in mine])
        c = 10.0 ** (cn0 / 10.0)
        th_costas = np.sqrt(1.0 / (2.0 * T_S * c) * (1.0 + 1.0 / (2.0 * T_S * c)))
        th_fll = float(np.sqrt(fll_single_variance_hz2(cn0, T_S)))
        step = np.diff(cmd)
        series[prn] = costas
        print(f"| {prn} | {cn0:.1f} | {np.std(costas):.3f} rad | {th_costas:.3f} | {np.std(fll):.2f} Hz | "
              f"{th_fll:.2f} | {np.std(step - step.mean()):.3f} Hz | {np.nanmedian(var):.2e} | "
              f"{float(pll_phase_variance_rad2(cn0, 15.0, 1e-3)):.2e} |")
    n = min(s.size for s in series.values())
    m = np.array([s[-n:] for s in series.values()])
    cc = np.corrcoef(m)[~np.eye(len(series), dtype=bool)]
    common = m.mean(axis=0)
    print(f"Costas cross-channel correlation min {cc.min():.2f} median {np.median(cc):.2f} "
          f"max {cc.max():.2f}; "
          f"channel mean std {common.std():.3f} rad, each minus it {np.min((m - common).std(1)):.3f}–"
          f"{np.max((m - common).std(1)):.3f} rad")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=40.0, help="seconds synthesized (hand-over ~14 s)")
    ap.add_argument("--settle", type=float, default=4.0, help="seconds after hand-over before statistics")
    ap.add_argument("--keep", type=Path, default=None, help="keep the recordings here")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="vpn-") as tmp:
        work = args.keep or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        for label, h0 in (("scenario clock (TCXO h0 = 2e-20)", None), ("clock with h0 = 0", 0.0)):
            t = time.perf_counter()
            rec = synthesize(work / f"kart-h0-{'default' if h0 is None else 'zero'}.mcap", args.duration, h0)
            rows, t_eng = replay(rec)
            _say(f"{label}: synthesized and replayed in {time.perf_counter() - t:.0f} s")
            report(label, rows, t_eng, args.settle)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
