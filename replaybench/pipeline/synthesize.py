"""Synthesize a recording from a scenario: the IQ generator and the sensor simulators, written
through the recording store (the only place where synth meets store).

The recording holds /iq/L1 (100 ms blocks), /nav (the RINEX file verbatim plus parsed records),
/reference, /imu, /odometer, /visual (as configured), /gnss/truth (10 Hz, per satellite) and
provenance {kind: synthesized, seed, scenario name, scenario text, duration, PRNs, and
frontend_filter_loss_db: the C/N0 loss of the front-end filter, the difference between the truth's
cn0_dbhz and cn0_filtered_dbhz}. The store writes
to a temporary file and renames it on success, so a failure leaves nothing behind."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from replaybench.core.errors import ConfigError, InputFormatError
from replaybench.core.gpstime import NS_PER_S
from replaybench.gnss.rinex import parse_nav
from replaybench.store.writer import RecordingWriter
from replaybench.synth.iq import IqGenerator
from replaybench.synth.scenario import Scenario, load_scenario
from replaybench.synth.sensors import generate_sensor_logs

__all__ = ["SynthResult", "synthesize", "synthesize_file", "build_generator"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class SynthResult:
    path: Path
    n_blocks: int
    n_samples: int
    prns: tuple[int, ...]
    duration_s: float


def _read_nav_text(scenario: Scenario, base_dir: Path) -> str:
    path = scenario.nav_path(base_dir)
    try:
        return path.read_text(encoding="ascii", errors="replace")
    except FileNotFoundError:
        raise ConfigError(f"scenario field 'nav': {path} does not exist") from None


def build_generator(scenario: Scenario, base_dir: Path, duration_s: float | None = None):
    """(IqGenerator, nav text, nav data, trajectory) for a scenario whose YAML lives in base_dir."""
    text = _read_nav_text(scenario, base_dir)
    try:
        nav = parse_nav(text, source=str(scenario.nav_path(base_dir)))
    except InputFormatError as exc:
        raise ConfigError(f"scenario field 'nav': {exc}") from None
    dur = float(duration_s if duration_s is not None else scenario.duration_s)
    t0_s = scenario.start_gps_ns / NS_PER_S
    trajectory = scenario.trajectory.build(t0_s, dur)
    return IqGenerator(scenario, nav, trajectory, duration_s=dur), text, nav, trajectory


def synthesize(scenario: Scenario, out, *, base_dir: Path | str = ".", scenario_text: str = "",
               progress: Callable[[int], None] | None = None, workers: int = 1) -> SynthResult:
    """Write the recording of ``scenario`` to ``out``. ``progress(n_blocks_done)`` is called
    after every IQ block; ``workers`` threads generate blocks concurrently (same output)."""
    out = Path(out)
    if not out.parent.is_dir():
        raise ConfigError(f"output directory {out.parent} does not exist")
    base_dir = Path(base_dir)
    gen, nav_text, nav, trajectory = build_generator(scenario, base_dir)
    fe = scenario.frontend
    provenance = {"kind": "synthesized", "seed": scenario.seed, "scenario": scenario.name,
                  "duration_s": gen.duration_s, "scenario_text": scenario_text,
                  "prns": [int(p) for p in gen.prns], "frontend_filter_loss_db": gen.filter_loss_db}
    frontend = (f"synthesized GPS L1 C/A, fs {fe.sample_rate_hz:g} Hz, bandwidth {fe.bandwidth_hz} Hz, "
                f"{fe.sample_format} {gen.bits} bit")
    t0_s = scenario.start_gps_ns / NS_PER_S
    sensors = generate_sensor_logs(trajectory, t0_s, gen.duration_s, scenario.sensors, scenario.seed)
    with RecordingWriter(out, start_gps_ns=scenario.start_gps_ns, title=scenario.name,
                         site=scenario.description, frontend=frontend, provenance=provenance) as writer:
        writer.add_band("L1", sample_rate_hz=fe.sample_rate_hz, center_freq_hz=fe.center_freq_hz,
                        if_freq_hz=fe.if_freq_hz, sample_format=fe.sample_format, bits=min(gen.bits, 32),
                        block_samples=gen.block_samples)
        writer.attach_nav(nav_text, name=scenario.nav_path(base_dir).name,
                          records=nav.to_records())
        pending = next(sensors, None)
        for blk in gen.blocks(workers=workers):
            writer.write_iq("L1", blk.raw)
            writer.write_sensor("/gnss/truth", blk.truth)
            t_end = t0_s + (blk.index + 1) * gen.block_samples / gen.fs
            while pending is not None and pending[1]["t_gps_s"][0] < t_end:
                writer.write_sensor(*pending)
                pending = next(sensors, None)
            if progress is not None:
                progress(blk.index + 1)
        while pending is not None:
            writer.write_sensor(*pending)
            pending = next(sensors, None)
    return SynthResult(out, gen.n_blocks, gen.n_blocks * gen.block_samples, tuple(int(p) for p in gen.prns),
                       gen.duration_s)


def synthesize_file(scenario_path, out, *, duration_s: float | None = None, seed: int | None = None,
                    progress: Callable[[int], None] | None = None, workers: int = 1) -> SynthResult:
    """Load a scenario YAML (with optional --duration/--seed overrides) and synthesize it."""
    scenario, text = load_scenario(scenario_path, duration_s=duration_s, seed=seed)
    return synthesize(scenario, out, base_dir=Path(scenario_path).resolve().parent, scenario_text=text,
                      progress=progress, workers=workers)
