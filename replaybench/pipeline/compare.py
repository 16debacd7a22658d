"""Runs read back from their directories, and the comparison of two runs (live vs replay, clean vs
jammed, two receiver modes): the difference of every metric plus an overlaid HPE CDF and HPE over
time in an HTML report.

A run directory holds ``metrics.json`` and ``epochs.csv`` (the scored epochs behind the metrics,
written by the score stage): comparing never needs the recording, so runs made with
``--no-keep-recording`` compare too."""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from replaybench.core.errors import CorruptRecordingError, NotFoundError
from replaybench.pipeline.atomic import write_text_atomic
from replaybench.scoring.compare import compare_metrics
from replaybench.scoring.metrics import ScoredEpochs

__all__ = ["RunData", "load_run", "write_scored_epochs", "read_scored_epochs", "compare_runs",
           "write_compare_report", "EPOCH_COLUMNS"]

EPOCH_COLUMNS = ("t_gps_s", "hpe_m", "east_m", "north_m", "up_m", "ref_x_m", "ref_y_m", "ref_z_m")


@dataclass(slots=True)
class RunData:
    """One finished run: its metrics.json payload and scored epochs. Shapes: t_gps_s (n,),
    hpe_m (n,), enu_err_m (n, 3), ref_ecef_m (n, 3). ``windows`` are the impairment intervals
    (absolute GPS s, label); ``t0_gps_s`` is the run start."""

    run_dir: Path
    label: str
    payload: dict
    t_gps_s: np.ndarray
    hpe_m: np.ndarray
    enu_err_m: np.ndarray
    ref_ecef_m: np.ndarray
    t0_gps_s: float
    windows: list[tuple[float, float, str]] = field(default_factory=list)

    @property
    def metrics(self) -> dict:
        return self.payload.get("metrics", {})


def write_scored_epochs(path: str | Path, epochs: ScoredEpochs) -> Path:
    """``epochs.csv``: one row per scored epoch (EPOCH_COLUMNS), written atomically."""
    path = Path(path)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(EPOCH_COLUMNS)
    for k in range(epochs.t_gps_s.size):
        e, r = epochs.enu_err_m[k], epochs.ref_ecef_m[k]
        w.writerow([f"{epochs.t_gps_s[k]:.6f}", f"{epochs.hpe_m[k]:.4f}", f"{e[0]:.4f}", f"{e[1]:.4f}",
                    f"{e[2]:.4f}", f"{r[0]:.4f}", f"{r[1]:.4f}", f"{r[2]:.4f}"])
    return write_text_atomic(path, buf.getvalue())


def read_scored_epochs(path: str | Path) -> dict[str, np.ndarray]:
    """``epochs.csv`` → column name → array (n,)."""
    path = Path(path)
    try:
        rows = list(csv.DictReader(io.StringIO(path.read_text(encoding="utf-8"))))
    except FileNotFoundError:
        raise NotFoundError(f"{path} does not exist (runs older than epochs.csv: run again)") from None
    try:
        return {c: np.array([float(r[c]) for r in rows], dtype=float) for c in EPOCH_COLUMNS}
    except (KeyError, TypeError, ValueError):
        raise CorruptRecordingError(f"{path}: expected columns {', '.join(EPOCH_COLUMNS)}") from None


def load_run(run_dir: str | Path, label: str | None = None) -> RunData:
    """A run directory (``replaybench run --out DIR``) → :class:`RunData`."""
    run_dir = Path(run_dir)
    mpath = run_dir / "metrics.json"
    if not mpath.exists():
        raise NotFoundError(f"{run_dir} is not a run directory: it has no metrics.json")
    try:
        payload = json.loads(mpath.read_text(encoding="utf-8"))
    except ValueError:
        raise CorruptRecordingError(f"{mpath} is not valid JSON") from None
    ep = read_scored_epochs(run_dir / "epochs.csv")
    window = payload.get("metrics", {}).get("window_s")
    first = float(ep["t_gps_s"][0]) if ep["t_gps_s"].size else 0.0
    t0 = payload.get("t0_gps_s", window[0] if window else first)
    windows = [(float(a), float(b), str(c)) for a, b, c in payload.get("impairment_windows", [])]
    return RunData(
        run_dir=run_dir, label=label or f"{run_dir.name} ({payload.get('mode', '?')})", payload=payload,
        t_gps_s=ep["t_gps_s"], hpe_m=ep["hpe_m"],
        enu_err_m=np.stack([ep["east_m"], ep["north_m"], ep["up_m"]], axis=1),
        ref_ecef_m=np.stack([ep["ref_x_m"], ep["ref_y_m"], ep["ref_z_m"]], axis=1),
        t0_gps_s=float(t0), windows=windows)


def _identity(run: RunData) -> dict:
    p = run.payload
    return {"run_dir": str(run.run_dir), "label": run.label, "name": p.get("name"), "mode": p.get("mode"),
            "run_id": p.get("run_id")}


def compare_runs(a: RunData, b: RunData) -> dict:
    """{"a": identity, "b": identity, "metrics": {key: {"a", "b", "diff" (b − a)}}}."""
    return {"a": _identity(a), "b": _identity(b), "metrics": compare_metrics(a.metrics, b.metrics)}


def _labels(a: RunData, b: RunData) -> tuple[str, str]:
    if a.label != b.label:
        return a.label, b.label
    return f"A: {a.label}", f"B: {b.label}"


def write_compare_report(a: RunData, b: RunData, out_html: str | Path) -> Path:
    """Self-contained HTML: both runs' metrics and their difference, overlaid HPE CDF and HPE over
    time (time since each run's start). Plots (SVG and PNG) go to ``<stem>_plots/`` beside it."""
    from replaybench.pipeline.report import code_version, write_report
    from replaybench.pipeline.report_plots import plot_both
    from replaybench.scoring import plots

    out_html = Path(out_html)
    pdir = out_html.with_name(out_html.stem + "_plots")
    la, lb = _labels(a, b)
    cdf = plot_both(plots.plot_hpe_cdf, pdir, "hpe_cdf", {la: a.hpe_m, lb: b.hpe_m}, title="HPE CDF: A vs B")
    windows = [(s - r.t0_gps_s, e - r.t0_gps_s, f"{tag}: {lab}")
               for tag, r in (("A", a), ("B", b)) for s, e, lab in r.windows]
    series = {la: (a.t_gps_s - a.t0_gps_s, a.hpe_m), lb: (b.t_gps_s - b.t0_gps_s, b.hpe_m)}
    hpe_t = plot_both(plots.plot_hpe_time, pdir, "hpe_time", series, 0.0, windows=windows,
                      title="HPE over time (since each run's start)")
    diff = compare_metrics(a.metrics, b.metrics)
    runs = {la: a.metrics, lb: b.metrics, "B − A": {k: v["diff"] for k, v in diff.items()}}
    prov = {"code_version": code_version(), "A": f"{a.run_dir} (run {a.payload.get('run_id')})",
            "B": f"{b.run_dir} (run {b.payload.get('run_id')})"}
    configs = {"A: metrics.json": json.dumps(a.payload.get("metrics", {}), indent=2, sort_keys=True),
               "B: metrics.json": json.dumps(b.payload.get("metrics", {}), indent=2, sort_keys=True)}
    return write_report(out_html, f"replaybench comparison: {la} vs {lb}", runs,
                        [("HPE CDF", cdf), ("HPE over time", hpe_t)], configs, prov)
