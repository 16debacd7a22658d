"""The tightly coupled modes on IQ: scalar tracking channels produce the observables, a
:class:`~replaybench.receiver.fusion.tc.TcNavigator` (GNSS/INS, optionally + odometer and
visual) turns them and the recording's sensor logs into the fixes.

During a GNSS outage the scalar receiver still emits its epochs (without observations); the
navigator then coasts on the INS and the aiding sensors. A fix stays valid through the outage while
odometer / visual updates keep arriving (``tc-ms``); free inertial coasting is valid only for
``TcConfig.max_inertial_coast_s`` after the last accepted GNSS update (``TcNavigator.fix_validity``)."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Iterator

import numpy as np

from replaybench.core.records import IqBlock
from replaybench.receiver.fusion.tc import TcNavigator
from replaybench.receiver.scalar import EpochOutput, ScalarReceiver

__all__ = ["CoupledReceiver", "SensorFeed", "follow_steering", "sensor_batches", "invalid_reason"]

LOOKAHEAD_S = 1.0  # sensor rows are read this far beyond each GNSS epoch


def sensor_batches(topics: dict[str, np.ndarray], batch_s: float = 1.0) -> Iterator[tuple[str, np.ndarray]]:
    """``(topic, rows)`` batches of about ``batch_s`` from whole sensor arrays, in time order of
    their first row (what :meth:`TcNavigator.run` expects)."""
    pieces = []
    for topic, rows in topics.items():
        if rows.size == 0:
            continue
        t = rows["t_gps_s"]
        edges = np.searchsorted(t, np.arange(t[0], t[-1] + batch_s, batch_s), side="left")
        edges = np.unique(np.append(edges, t.size))
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            if b > a:
                pieces.append((float(t[a]), topic, rows[a:b]))
    pieces.sort(key=lambda p: (p[0], p[1]))
    for _, topic, rows in pieces:
        yield topic, rows


class SensorFeed:
    """Hands time-ordered ``(topic, rows)`` batches to a navigator until the sensors cover a time."""

    def __init__(self, sensors: Iterable[tuple[str, np.ndarray]]) -> None:
        self._it = iter(sensors)
        self._done = False
        self._t_last_s = -np.inf

    def feed(self, navigator: TcNavigator, t_until_s: float) -> None:
        """Add batches to ``navigator`` until its last sensor row is at or after ``t_until_s``."""
        while not self._done and self._t_last_s < t_until_s:
            try:
                topic, rows = next(self._it)
            except StopIteration:
                self._done = True
                return
            navigator.add_sensor(topic, rows)
            if rows.size:
                self._t_last_s = max(self._t_last_s, float(rows["t_gps_s"][-1]))


def follow_steering(navigator: TcNavigator, ep: EpochOutput) -> None:
    """A valid scalar fix steers the scalar receiver's clock by its bias estimate
    (``ScalarReceiver._epoch``): the pseudoranges of the following epochs are shorter by that much,
    so the navigator's nominal clock bias moves with them (it is not a range change)."""
    if ep.fix.valid and np.isfinite(ep.fix.clock_bias_m):
        navigator.shift_clock(-float(ep.fix.clock_bias_m))


def invalid_reason(navigator: TcNavigator, ep: EpochOutput) -> str:
    """Why a navigator fix is not valid: its own reason once initialised, else the scalar one's."""
    if navigator.initialised and navigator.invalid_reason:
        return navigator.invalid_reason
    return ep.reason or "navigation filter not initialised"


class CoupledReceiver:
    """``process_block(IqBlock) -> list[EpochOutput]`` like the scalar receiver, with the fix of
    every epoch replaced by the navigator's."""

    def __init__(self, scalar: ScalarReceiver, navigator: TcNavigator,
                 sensors: Iterable[tuple[str, np.ndarray]] = ()) -> None:
        self.scalar, self.nav = scalar, navigator
        self._sensors = SensorFeed(sensors)
        self.n_fused = 0

    def process_block(self, block: IqBlock) -> list[EpochOutput]:
        out = []
        for ep in self.scalar.process_block(block):
            self._sensors.feed(self.nav, ep.t_gps_s + LOOKAHEAD_S)
            fix = self.nav.process_epoch(ep.t_gps_s, ep.observations, ep.fix)
            follow_steering(self.nav, ep)
            self.n_fused += int(self.nav.initialised)
            reason = "" if fix.valid else invalid_reason(self.nav, ep)
            out.append(dataclasses.replace(ep, fix=fix, reason=reason))  # sample index, observations kept
        return out

    def summary(self) -> dict:
        s = dict(self.scalar.summary())
        s["fusion_epochs"] = self.n_fused
        s["fusion_initialised"] = bool(self.nav.initialised)
        return s
