"""Receiver construction by mode name (DESIGN.md receiver modes). ``scalar`` is built in; the
fusion work registers ``tc``, ``tc-ms``, ``utc`` and ``utc-ms`` with ``register_mode``.

A factory is called as ``factory(cfg, sample_rate_hz=..., if_freq_hz=..., nav=..., approx_ecef_m=...,
sensors=...)`` and returns an object with ``process_block(IqBlock) -> list[EpochOutput]`` and
``summary() -> dict`` (see ``receiver.scalar.ScalarReceiver``)."""

from __future__ import annotations

import importlib
from collections.abc import Callable

from replaybench.core.constants import C_MPS, CA_CHIP_RATE_HZ
from replaybench.core.errors import ConfigError
from replaybench.receiver.config import ReceiverConfig
from replaybench.receiver.scalar import ScalarReceiver

__all__ = [
    "register_mode", "available_modes", "make_receiver", "fusion_settings", "code_loop_variance_b_m2hz",
    "DecodedNav",
]

_FACTORIES: dict[str, Callable] = {}
CHIP_M = C_MPS / CA_CHIP_RATE_HZ  # C/A chip length [m]
IQ_PR_SIGMA2_A_M2 = 0.05  # pseudorange variance floor of the fusion modes on IQ [m²]
# Receiver clock of the fusion modes on IQ: a TCXO (white FM h0 ≈ 2e-20 s, random-walk FM
# h−2 ≈ 4e-23 /s; two-state model of Brown & Hwang: q_φ = c²h0/2 ≈ 9e-4 m²/s, q_f = 2π²c²h−2 ≈
# 7e-5 m²/s³) with a margin of ten; the TcConfig defaults (0.1 / 0.1) cover any oscillator, and
# their drift noise dominates the vector loop's carrier command (0.46 against 0.07 Hz² on the kart).
IQ_CLOCK_PSD = {"clock_phase_psd_m2ps": 1.0e-2, "clock_freq_psd_m2ps3": 1.0e-3}


def register_mode(name: str, factory: Callable) -> None:
    """Register (or replace) the factory of a receiver mode."""
    _FACTORIES[name] = factory


def available_modes() -> tuple[str, ...]:
    return tuple(sorted(_FACTORIES))


def _scalar(
    cfg: ReceiverConfig,
    *,
    sample_rate_hz: float,
    if_freq_hz: float = 0.0,
    nav=None,
    approx_ecef_m=None,
    sensors=None,
) -> ScalarReceiver:
    del sensors  # GNSS only
    return ScalarReceiver(cfg, sample_rate_hz, if_freq_hz, nav=nav, approx_ecef_m=approx_ecef_m)


register_mode("scalar", _scalar)


class DecodedNav:
    """The ephemerides and Klobuchar coefficients a scalar receiver has decoded so far (a live view:
    PRN → ephemeris via ``get``, ``iono``), for navigation filters of a cold start."""

    def __init__(self, receiver: ScalarReceiver) -> None:
        self._rx = receiver

    def get(self, prn: int):
        return self._rx.ephs.get(prn)

    @property
    def iono(self):
        return self._rx.iono


def _fused(name: str, build_filter: str, receiver: str):
    """Factory of a fusion mode: scalar tracking channels plus a navigation filter over the
    recording's sensor logs. ``build_filter`` and ``receiver`` are ``module:name`` references,
    imported at build time so that the scalar mode never loads the fusion code."""

    def factory(
        cfg: ReceiverConfig,
        *,
        sample_rate_hz: float,
        if_freq_hz: float = 0.0,
        nav=None,
        approx_ecef_m=None,
        sensors=None,
    ):
        if nav is None:
            raise ConfigError(f"receiver mode {name} needs the recording's /nav (broadcast ephemerides)")
        if sensors is None:
            raise ConfigError(f"receiver mode {name} needs the recording's /imu log; this recording has none")
        scalar = ScalarReceiver(cfg, sample_rate_hz, if_freq_hz, nav=nav, approx_ecef_m=approx_ecef_m)
        # a cold start knows no ephemeris: the filter sees only what the receiver has decoded
        source = DecodedNav(scalar) if cfg.start == "cold" else nav
        filt = _load(build_filter)(fusion_settings(cfg), source)
        return _load(receiver)(scalar, filt, sensors)

    return factory


def code_loop_variance_b_m2hz(cfg: ReceiverConfig) -> float:
    """b of σ²_ρ = a + b·10^(−C/N0/10) for the scalar receiver's own code loop after bit sync: the
    early−late power DLL thermal noise σ² = B_n·D/(2c)·(1 + 2/((2 − D)Tc)) chip² (REFERENCE.md; the
    squaring-loss term is < 1 % above 35 dB-Hz at T = 20 ms) gives b = B_n·D/2·λ_chip² [m²·Hz]."""
    t = cfg.tracking
    return t.dll_bw_narrow_hz * t.early_late_chips / 2.0 * CHIP_M**2


def fusion_settings(cfg: ReceiverConfig) -> dict:
    """The navigation-filter settings of a fusion mode on IQ: ``cfg.fusion`` over defaults matched to
    the receiver (pseudorange variance of the scalar channels' DLL, ``a`` = ``IQ_PR_SIGMA2_A_M2``
    for the residual correlated errors; a TCXO clock, ``IQ_CLOCK_PSD``). The thesis' generic
    pseudorange model (``GnssMeasurementConfig`` defaults) is about four times more conservative
    than these loops."""
    gnss = {"pr_sigma2_a_m2": IQ_PR_SIGMA2_A_M2, "pr_sigma2_b_m2hz": code_loop_variance_b_m2hz(cfg)}
    user = {**IQ_CLOCK_PSD, **cfg.fusion}
    if isinstance(user.get("gnss"), dict):
        gnss.update(user["gnss"])
    elif "gnss" in user:
        return user  # not a mapping: let the filter's validation name the field
    user["gnss"] = gnss
    return user


def _load(ref: str):
    module, _, attr = ref.partition(":")
    return getattr(importlib.import_module(module), attr)


_TC = "replaybench.receiver.fusion.tc"
_VEC = "replaybench.receiver.fusion.vector"
# tc / tc-ms: the EKF replaces the fixes; utc / utc-ms: after hand-over it drives the NCOs
register_mode("tc", _fused("tc", f"{_TC}:build_tc", "replaybench.receiver.fusion.coupled:CoupledReceiver"))
register_mode(
    "tc-ms", _fused("tc-ms", f"{_TC}:build_tc_ms", "replaybench.receiver.fusion.coupled:CoupledReceiver")
)
register_mode(
    "utc", _fused("utc", f"{_VEC}:build_utc", "replaybench.receiver.fusion.vector_receiver:VectorReceiver")
)
register_mode(
    "utc-ms",
    _fused("utc-ms", f"{_VEC}:build_utc_ms", "replaybench.receiver.fusion.vector_receiver:VectorReceiver"),
)


def make_receiver(mode: str, cfg: ReceiverConfig, **kwargs):
    """Build the receiver of ``mode``; an unknown mode is a ConfigError listing the known ones."""
    try:
        factory = _FACTORIES[mode]
    except KeyError:
        raise ConfigError(
            f"unknown receiver mode {mode!r}; available: {', '.join(available_modes())}"
        ) from None
    return factory(cfg, **kwargs)
