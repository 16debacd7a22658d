"""Commands ``impair`` (apply an impairment spec to a recording) and ``analyze`` (PSD,
histogram, power and interference flags of a recording at chosen instants).

Output sample format of ``impair`` (never clipped silently):
* the chain ends with ``quantize`` → the quantizer's format (levels or codes, see
  replaybench.impair.quantization), bits = the quantizer's bits;
* otherwise ``--out-format`` if given, else cf32 for complex recordings (float, cannot clip) and
  the input format for real IF ones (i16 for packed2 input); integer formats keep the input's
  scale. A sample beyond
  the integer range saturates (counted, warned) only if the chain has a ``clip`` step — the
  user asked for clipping; without one it is an error that names the time and the remedy.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import click
import numpy as np

from replaybench.core.errors import ConfigError, InputFormatError, NotFoundError
from replaybench.impair import ImpairmentSpec
from replaybench.impair.analysis import analyze_block, compare_fidelity
from replaybench.pipeline.impair import impair_recording
from replaybench.store import open_recording

__all__ = ["register"]

log = logging.getLogger(__name__)


def _load_spec(path: Path) -> ImpairmentSpec:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputFormatError(f"cannot read --spec {path}: {exc.strerror}") from None
    return ImpairmentSpec.from_yaml(text, source=str(path))


@click.command("impair")
@click.argument("recording", type=click.Path(path_type=Path))
@click.option("--spec", "spec_path", type=click.Path(path_type=Path), required=True,
              help="YAML with an 'impairments:' list (or a bare list).")
@click.option("--out", type=click.Path(path_type=Path), required=True, help="Recording to write (.mcap).")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Scenario seed.")
@click.option("--noise-power", type=float, help="Noise floor (mean |x|² per sample) instead of measuring it.")
@click.option("--out-format", help="Output sample format when the chain does not end with quantize.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
def impair(recording, spec_path, out, seed, noise_power, out_format, as_json, quiet):
    """Apply interference / front-end / quantization steps to RECORDING, streaming block by block."""
    if Path(out).resolve() == Path(recording).resolve():
        raise ConfigError("--out must differ from the input recording")
    summary = impair_recording(recording, _load_spec(spec_path), out, seed, noise_power=noise_power,
                               out_format=out_format, quiet=quiet)
    if as_json:
        click.echo(json.dumps(summary, indent=2, default=float))
        return
    for band, b in summary["bands"].items():
        steps = ", ".join(s["type"] for s in b["chain"]["steps"])
        click.echo(f"{band}: {steps} → {b['sample_format']} ({b['bits']} bit), noise floor "
                   f"{10 * np.log10(b['noise_power']):.2f} dB, {b['storage_bytes'] / 1e6:.1f} MB")
    click.echo(f"wrote {out}")


@click.command("analyze")
@click.argument("recording", type=click.Path(path_type=Path))
@click.option("--at", "at_s", type=float, multiple=True, required=True, help="Start time [s] (repeatable).")
@click.option("--span", "span_s", type=float, default=0.1, show_default=True, help="Analysed span [s].")
@click.option("--band", default="L1", show_default=True)
@click.option("--compare", "ref_path", type=click.Path(path_type=Path),
              help="Reference recording of the same scene: add the fidelity comparison.")
@click.option("--plot", "plot_path", type=click.Path(path_type=Path), help="PNG or SVG to write.")
@click.option("--json", "as_json", is_flag=True, help="Print results as JSON.")
def analyze(recording, at_s, span_s, band, ref_path, plot_path, as_json):
    """PSD, histogram, power over time and interference flags of RECORDING at chosen instants."""
    if not span_s > 0:
        raise ConfigError(f"--span must be > 0, got {span_s}")
    results = []
    with open_recording(recording) as reader:
        if band not in reader.bands:
            have = ", ".join(reader.bands) or "none"
            raise NotFoundError(f"{recording} has no band {band!r} (bands: {have})")
        fs = reader.bands[band].sample_rate_hz
        ref = open_recording(ref_path) if ref_path else None
        try:
            for i, t in enumerate(at_s):
                x = reader.read_iq_samples(band, t, span_s)
                a = analyze_block(x, fs, t_s=t)
                item = a.summary()
                if ref is not None:
                    item["fidelity"] = compare_fidelity(ref.read_iq_samples(band, t, span_s), x, fs).summary()
                if plot_path:
                    from replaybench.impair.plot import plot_analysis

                    p = Path(plot_path)
                    target = p if len(at_s) == 1 else p.with_name(f"{p.stem}_{i}{p.suffix}")
                    item["plot"] = str(plot_analysis(a, target, title=f"{Path(recording).name} t = {t:g} s"))
                results.append(item)
        finally:
            if ref is not None:
                ref.close()
    if as_json:
        click.echo(json.dumps(results, indent=2, default=float))
        return
    for r in results:
        f = r["flags"]
        flags = [k for k in ("spectral_peak", "non_gaussian", "power_jump") if f[k]] or ["none"]
        click.echo(f"t={r['t_s']:g} s span={r['span_s']:g} s power={r['power_db']:.2f} dB "
                   f"kurtosis={f['kurtosis']:.3f} saturated={r['saturated_fraction']:.2e} "
                   f"flags: {', '.join(flags)}")
        if "fidelity" in r:
            fl = r["fidelity"]
            click.echo(f"  vs reference: PSD rms {fl['psd_diff_rms_db']:.2f} dB, histogram distance "
                       f"{fl['hist_distance']:.3f}, flags: {', '.join(fl['flags']) or 'none'}")


def register(group: click.Group) -> None:
    """Add ``impair`` and ``analyze`` to the ``replaybench`` group."""
    group.add_command(impair)
    group.add_command(analyze)
