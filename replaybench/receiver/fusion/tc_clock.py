"""Receiver clock steps in the tightly coupled filter.

A receiver clock step (a millisecond jump, or time steering by the receiver) moves every
pseudorange of a system by the same amount; left alone, the gate would reject those rows for good.
:func:`absorb_clock_jump` detects a common step in one epoch's pseudorange innovations and moves the
nominal clock bias of that system onto it."""

from __future__ import annotations

import logging

import numpy as np

from replaybench.receiver.fusion.error_model import CLK_GAL, CLK_GPS
from replaybench.receiver.fusion.gnss_updates import GALILEO_PRN_OFFSET, ClockState, MeasurementBlock
from replaybench.receiver.fusion.tc_config import TcConfig

__all__ = ["absorb_clock_jump"]

_LOG = logging.getLogger(__name__)


def absorb_clock_jump(block: MeasurementBlock, clock: ClockState, P: np.ndarray, cfg: TcConfig) -> None:
    """Per system with at least four pseudorange rows: when the median innovation is beyond
    ``clock_jump_m`` and every innovation agrees with it to ``clock_jump_spread_m``, move the
    system's clock bias in ``clock`` by the median, re-open its variance in ``P`` (18, 18) to
    ``init_clock_bias_sigma_m`` (decorrelated from the other states) and subtract the step from the
    innovations of ``block``. ``clock``, ``P`` and ``block`` are updated in place."""
    for system_gal in (False, True):
        rows = [
            i
            for i, (k, p) in enumerate(zip(block.kinds, block.prns, strict=True))
            if k == "pr" and (p > GALILEO_PRN_OFFSET) == system_gal
        ]
        if len(rows) < 4:
            continue
        nu = block.innovation[rows]
        step = float(np.median(nu))
        if abs(step) < cfg.clock_jump_m or np.max(np.abs(nu - step)) > cfg.clock_jump_spread_m:
            continue
        idx = CLK_GAL if system_gal else CLK_GPS
        if system_gal:
            clock.bias_gal_m += step
        else:
            clock.bias_gps_m += step
        block.innovation[rows] -= step
        P[idx, :] = 0.0
        P[:, idx] = 0.0
        P[idx, idx] = cfg.init_clock_bias_sigma_m**2
        _LOG.info("receiver clock step of %.1f m absorbed (%s)", step, "Galileo" if system_gal else "GPS")
