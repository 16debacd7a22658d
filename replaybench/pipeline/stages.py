"""The stages of a run, each a thin call into its package (kept apart from run.py's control flow)."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from replaybench.core.errors import NotFoundError
from replaybench.core.frames import ecef_to_enu
from replaybench.core.gpstime import NS_PER_S
from replaybench.pipeline import report_plots
from replaybench.pipeline.atomic import write_text_atomic
from replaybench.pipeline.compare import write_scored_epochs
from replaybench.pipeline.report import code_version, write_report
from replaybench.pipeline.report_plots import plot_both
from replaybench.pipeline.results import read_result_channels, read_result_fixes
from replaybench.pipeline.scoring_io import reference_from_rows
from replaybench.pipeline.spec import RunSpec
from replaybench.receiver.config import ReceiverConfig
from replaybench.scoring import plots
from replaybench.scoring.cn0_stats import cn0_per_satellite
from replaybench.scoring.metrics import ScoreConfig, score

__all__ = ["synth_stage", "impair_stage", "receive_stage", "score_stage", "impairment_windows"]

Report = Callable[[float], None]
BLOCK_S = 0.1  # synthesized recordings use 100 ms blocks


def synth_stage(spec: RunSpec, out: Path, report: Report) -> None:
    import yaml

    from replaybench.pipeline.synthesize import synthesize
    from replaybench.synth.scenario import parse_scenario

    scenario = parse_scenario(
        spec.scenario, source=f"scenario of run {spec.name}", duration_s=spec.duration_s, seed=spec.seed
    )
    n_blocks = max(1, math.ceil(scenario.duration_s / BLOCK_S))
    synthesize(
        scenario,
        out,
        base_dir=Path(spec.base_dir or "."),
        scenario_text=yaml.safe_dump(spec.scenario, sort_keys=False),
        progress=lambda n: report(n / n_blocks),
    )


def impair_stage(src: Path, out: Path, impairments: list[dict], seed: int | None, report: Report) -> dict:
    from replaybench.impair.config import parse_impairments
    from replaybench.pipeline.impair import impair_recording

    spec = parse_impairments(impairments)
    return impair_recording(src, spec, out, int(seed or 0), progress=report)


def receive_stage(
    rec: Path,
    out: Path,
    mode: str,
    cfg: ReceiverConfig,
    duration_s: float | None,
    report: Report,
    external: dict | None = None,
) -> dict:
    """Built-in receiver modes, or the external device under test for mode ``gnss-sdr``
    (``external`` = the scenario's ``receiver.gnss_sdr`` mapping)."""
    from replaybench.pipeline.receive import receive
    from replaybench.store import open_recording

    with open_recording(rec) as r:
        total = r.duration_s("L1") if "L1" in r.bands else 0.0
        if duration_s is not None:
            total = min(total, duration_s)
        done = [0.0]

        def step(seconds: float) -> None:
            done[0] += seconds
            report(done[0] / total if total else 1.0)

        if mode != "gnss-sdr":
            return receive(r, out, mode=mode, cfg=cfg, duration_s=duration_s, progress=step)
    from replaybench.pipeline.external import gnss_sdr_options, run_gnss_sdr

    opts = gnss_sdr_options(external)
    return run_gnss_sdr(rec, out, cfg=cfg, options=opts, duration_s=duration_s, progress=step)


def impairment_windows(
    impairments: list[dict], t0_s: float, duration_s: float
) -> list[tuple[float, float, str]]:
    """Shaded intervals (absolute GPS s) of the interference steps, for plots."""
    out = []
    for step in impairments:
        if step.get("type") in ("cw", "wideband", "chirp", "pulsed"):
            start = float(step.get("start_s", 0.0) or 0.0)
            end = float(step["end_s"]) if step.get("end_s") is not None else duration_s
            out.append((t0_s + start, t0_s + end, f"{step['type']} J/N {step.get('jn_db', '?')} dB"))
    return out


def _reference(r, rec: Path):
    """(reference, start ns, duration s, metadata) of an open recording."""
    if "/reference" not in r.topics():
        raise NotFoundError(f"recording {rec} has no /reference: nothing to score against")
    dur = r.duration_s("L1") if "L1" in r.bands else 0.0
    return reference_from_rows(r.read_sensor("/reference")), r.start_gps_ns, dur, r.meta


def _plots(
    run_dir: Path, name: str, epochs, fixes, ref, t0_s: float, windows, channels
) -> list[tuple[str, Path]]:
    """The scoring plots, each as SVG and PNG in ``plots/`` (the report embeds the SVG)."""
    pdir = run_dir / "plots"
    pdir.mkdir(exist_ok=True)
    out = [
        ("HPE CDF", plot_both(plots.plot_hpe_cdf, pdir, "hpe_cdf", {name: epochs.hpe_m})),
        (
            "HPE over time",
            plot_both(
                plots.plot_hpe_time, pdir, "hpe_time", {name: (epochs.t_gps_s, epochs.hpe_m)}, t0_s,
                windows=windows,
            ),
        ),
    ]
    origin = ref.ecef_m[0]
    ref_enu = ecef_to_enu(ref.ecef_m, origin)
    est = fixes.ecef_m[fixes.valid]
    out.append(
        (
            "Trajectory (ENU)",
            plot_both(
                plots.plot_trajectory_enu, pdir, "trajectory", ref_enu, {name: ecef_to_enu(est, origin)},
                path_index=2,
            ),
        )
    )
    if channels["t_gps_s"].size:
        out.append(
            (
                "C/N0 per satellite",
                plot_both(
                    plots.plot_cn0, pdir, "cn0", channels["t_gps_s"], channels["prn"], channels["cn0_dbhz"],
                    t0_s, windows=windows, path_index=3,
                ),
            )
        )
    return out


def _report_extras(
    r, run_dir: Path, ref, t0_s: float, duration: float, windows, channels, metrics: dict,
    summary: dict,
) -> tuple[list[tuple[str, Path]], list[tuple[str, str]], list[str]]:
    """Sky plot, IQ analysis figures, C/N0 table and receiver summary of an open recording:
    (figures, sections, notes)."""
    pdir = run_dir / "plots"
    figs, notes = [], []
    tracked = np.unique(channels["prn"][np.isfinite(channels["cn0_dbhz"])])
    sky, why = report_plots.skyplot_figure(r, ref.ecef_m[0], t0_s, duration, tracked, pdir)
    if sky is not None:
        figs.append(sky)
    else:
        notes.append(why)
    rel = [(a - t0_s, b - t0_s, lab) for a, b, lab in windows]
    times = report_plots.analysis_times(duration, rel)
    iq_figs, iq = report_plots.iq_analysis_figures(r, "L1", times, pdir)
    figs += iq_figs
    sections = [
        ("C/N0 per satellite", report_plots.cn0_table_html(metrics.get("cn0_per_prn", {}))),
        ("Receiver summary", report_plots.summary_html(summary, iq)),
    ]
    return figs, sections, notes


def score_stage(
    spec: RunSpec,
    rec: Path,
    result_mcap: Path,
    run_dir: Path,
    summary: dict,
    mode: str,
    cfg: ReceiverConfig,
    scenario_text: str,
) -> tuple[dict, dict[str, Path]]:
    """Score, plot, write metrics.json and report.html; returns (metrics, files)."""
    from replaybench.store import open_recording

    with open_recording(rec) as r:
        return _score_open(spec, r, rec, result_mcap, run_dir, summary, mode, cfg, scenario_text)


def _score_open(spec, r, rec, result_mcap, run_dir, summary, mode, cfg, scenario_text):
    ref, start_ns, duration, rec_meta = _reference(r, rec)
    t0_s = start_ns / NS_PER_S
    fixes = read_result_fixes(result_mcap)
    window = spec.score.get("window_s")
    cfg_score = ScoreConfig(
        rate_hz=cfg.pvt.rate_hz,
        t_start_gps_s=t0_s,
        window_s=(t0_s + float(window[0]), t0_s + float(window[1]))
        if window
        else (t0_s, t0_s + min(duration, spec.duration_s or duration)),
        tolerance_s=float(spec.score.get("tolerance_s", 0.06)),
    )
    metrics_obj, epochs = score(fixes, ref, cfg_score)
    channels = read_result_channels(result_mcap)
    metrics = metrics_obj.to_dict()
    metrics["cn0_per_prn"] = {
        str(k): v for k, v in cn0_per_satellite(channels["prn"], channels["cn0_dbhz"]).items()
    }
    windows = impairment_windows(spec.impairments, t0_s, duration)
    figs = _plots(run_dir, mode, epochs, fixes, ref, t0_s, windows, channels)
    extra_figs, sections, notes = _report_extras(
        r, run_dir, ref, t0_s, min(duration, spec.duration_s or duration), windows, channels, metrics,
        summary,
    )
    figs += extra_figs
    write_scored_epochs(run_dir / "epochs.csv", epochs)
    provenance = {
        "code_version": code_version(),
        "run_id": spec.run_id(),
        "seed": spec.seed,
        "mode": mode,
        "recording_sha256": json.dumps(rec_meta.get("sha256", {})),
        "recording_provenance": rec_meta.get("provenance", {}).get("kind", ""),
    }
    payload = {
        "run_id": spec.run_id(),
        "name": spec.name,
        "mode": mode,
        "metrics": metrics,
        "receiver_summary": summary,
        "provenance": provenance,
        "t0_gps_s": t0_s,
        "impairment_windows": [list(w) for w in windows],
    }
    mpath = write_text_atomic(
        run_dir / "metrics.json", json.dumps(payload, indent=2, sort_keys=True, default=_jsonable) + "\n"
    )
    configs = {
        "scenario / run": scenario_text or json.dumps(spec.model_dump(mode="json"), indent=2),
        "receiver": json.dumps({"mode": mode, **cfg.model_dump(mode="json")}, indent=2),
    }
    report = write_report(
        run_dir / "report.html",
        f"replaybench run {spec.name} ({mode})",
        {mode: metrics},
        figs,
        configs,
        provenance,
        messages=metrics_obj.messages + notes,
        sections=sections,
    )
    files = {
        "result_mcap": result_mcap,
        "metrics_json": mpath,
        "epochs_csv": run_dir / "epochs.csv",
        "report_html": report,
        "plots": run_dir / "plots",
    }
    return metrics, files


def _jsonable(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    return str(obj)
