"""Carrier-phase range rate (time-differenced carrier phase, "delta range") rows of the TC filter.

Between two consecutive GNSS epochs t₀ < t₁ of a channel in continuous phase lock, the carrier
phase (RINEX sign: Φ grows with the range) gives the mean pseudorange rate over the interval

    ρ̇̄ = λ (Φ(t₁) − Φ(t₀)) / (t₁ − t₀)

to a few mm/s (PLL jitter), where the Doppler of one epoch (``gnss_updates``, FLL/PLL frequency)
is good to about 0.1 m/s. It is what lets the carrier-smoothed WLS beat a filter on raw
pseudoranges and Doppler. The prediction is the change of the predicted geometric pseudorange
(receiver clock bias left out: it changes by the drift, which is added) between the antenna at t₁
and the antenna moved back by the nominal INS displacement over the interval,

    ρ̇̄̂ = (ρ̂(t₁, r₁) − ρ̂(t₀, r₁ − Δr)) / (t₁ − t₀) + d,     Δr = ∫ v̂ dt,

so satellite motion, satellite clock drift, Earth rotation and atmosphere changes cancel. The
error of the nominal mean velocity over 1 s is taken as the velocity error at t₁ (it changes by
less than the floor ``carrier_rate_sigma_mps`` over an interval on consumer MEMS), so the row is
∂/∂δv = −uᵀ, ∂/∂δd = 1, like the Doppler row. A row needs both epochs, the same channel lock
(lock time grown by the interval) and finite phases; slips left are caught by the χ² gate."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from replaybench.core.records import Observation
from replaybench.receiver.fusion.error_model import DRIFT, N_STATES, VEL
from replaybench.receiver.fusion.gnss_updates import (
    LAMBDA_L1_M,
    ClockState,
    GnssMeasurementConfig,
    MeasurementBlock,
    SatelliteSource,
    predict_satellites,
)

__all__ = ["PhaseMark", "CarrierRateRows"]

_LOCK_SLACK_S = 0.1  # lock time must grow by the interval minus this [s]
_MAX_INTERVAL_S = 2.0  # longer intervals between epochs: no row [s]


@dataclass(slots=True)
class PhaseMark:
    """One channel's carrier phase at the previous epoch."""

    t_rx_s: float
    phase_cycles: float
    pseudorange_m: float
    lock_time_s: float


class CarrierRateRows:
    """Keeps the previous epoch's phases and forms the carrier-rate rows of the next epoch."""

    def __init__(self, sigma_mps: float) -> None:
        self.sigma_mps = float(sigma_mps)
        self._marks: dict[int, PhaseMark] = {}

    def reset(self) -> None:
        self._marks.clear()

    def rows(
        self,
        obs: Sequence[Observation],
        used_prns: set[int],
        t_rx_s: float,
        pos_m: np.ndarray,
        disp_m: np.ndarray,
        clock: ClockState,
        source: SatelliteSource,
        cfg: GnssMeasurementConfig,
    ) -> MeasurementBlock:
        """Rows for the satellites of ``obs`` in ``used_prns`` (the pseudoranges that passed the
        masks) that had a mark at the previous epoch; every observation becomes the new mark.
        ``pos_m``: antenna at ``t_rx_s``; ``disp_m``: nominal antenna displacement since the
        previous epoch (3,)."""
        pairs = []
        for o in obs:
            mark = self._marks.get(o.prn)
            if o.prn in used_prns and mark is not None and self._continuous(mark, o, t_rx_s):
                pairs.append((o, mark))
        self._marks = {
            o.prn: PhaseMark(t_rx_s, o.carrier_phase_cycles, o.pseudorange_m, o.lock_time_s)
            for o in obs
            if np.isfinite(o.carrier_phase_cycles)
        }
        if not pairs:
            return MeasurementBlock(np.zeros(0), np.zeros((0, N_STATES)), np.zeros(0), [], [])
        zero = ClockState()
        still = np.zeros(3)
        prns = [o.prn for o, _ in pairs]
        now = predict_satellites(
            source, prns, t_rx_s, pos_m, still, zero, cfg, {o.prn: o.pseudorange_m for o, _ in pairs}
        )
        t0 = pairs[0][1].t_rx_s
        before = predict_satellites(
            source, prns, t0, pos_m - disp_m, still, zero, cfg, {o.prn: m.pseudorange_m for o, m in pairs}
        )
        nu, rows, out_prns = [], [], []
        for o, m in pairs:
            p1, p0 = now.get(o.prn), before.get(o.prn)
            if p1 is None or p0 is None:
                continue
            dt = t_rx_s - m.t_rx_s
            measured = LAMBDA_L1_M * (o.carrier_phase_cycles - m.phase_cycles) / dt
            predicted = (p1.pseudorange_m - p0.pseudorange_m) / dt + clock.drift_mps
            h = np.zeros(N_STATES)
            h[VEL] = -p1.los_e
            h[DRIFT] = 1.0
            nu.append(measured - predicted)
            rows.append(h)
            out_prns.append(o.prn)
        var = np.full(len(nu), self.sigma_mps**2)
        H = np.array(rows) if rows else np.zeros((0, N_STATES))
        return MeasurementBlock(np.array(nu, float), H, var, out_prns, ["cprr"] * len(nu))

    @staticmethod
    def _continuous(mark: PhaseMark, o: Observation, t_rx_s: float) -> bool:
        dt = t_rx_s - mark.t_rx_s
        return (
            0.0 < dt <= _MAX_INTERVAL_S
            and np.isfinite(o.carrier_phase_cycles)
            and o.lock_time_s >= mark.lock_time_s + dt - _LOCK_SLACK_S
        )
