"""IQ generator: C/N0 measured with the known code, truth consistency, determinism."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

from replaybench.core.constants import C_MPS, F_L1_HZ
from replaybench.core.sampleformat import decode_samples
from replaybench.dsp.codes import ca_code
from replaybench.pipeline.synthesize import build_generator
from replaybench.synth.scenario import parse_scenario

REPO = Path(__file__).resolve().parents[2]
FS = 4.0e6


def scenario(**over):
    base = {
        "name": "t", "seed": 7, "duration_s": 0.3, "start_gps": "2022-01-01T12:00:00",
        "nav": "scenarios/data/brdc0010.22n",
        "frontend": {"sample_rate_hz": FS, "bandwidth_hz": 2.5e6, "sample_format": "ci16"},
        "trajectory": {"type": "static", "position": [45.0625, 7.6622, 250.0]},
        "signals": {"cn0_dbhz": 45.0},
    }
    for key, value in over.items():
        base[key] = {**base[key], **value} if isinstance(value, dict) and key in base else value
    return parse_scenario(base, "test")


def generator(**over):
    gen, _, _, _ = build_generator(scenario(**over), REPO)
    return gen


def _replica(prn, row, n, start=0):
    """Code and carrier of the truth row, for samples start..start+n of its block."""
    t = (start + np.arange(n)) / FS
    fd = row["doppler_hz"]
    chips = row["code_phase_chips"] + t * 1.023e6 * (1.0 + fd / F_L1_HZ)
    code = ca_code(prn)[np.floor(np.mod(chips, 1023)).astype(np.int64)]
    return code * np.exp(2j * np.pi * (row["carrier_phase_cycles"] + fd * t))


def measured_cn0_dbhz(gen, prn, n_blocks):
    """Post-correlation C/N0 with the truth replica: 1 ms prompt P_m, signal = mean Re P,
    complex noise variance = var(Re P) + var(Im P), C/N0 = S²/(σ²·T) (T = 1 ms). With 2000
    prompts the estimate has a 1σ spread of about 0.1 dB."""
    prompts = []
    k = list(gen.prns).index(prn)
    for b in range(n_blocks):
        blk = gen.block(b)
        x = decode_samples(blk.raw, gen.scenario.frontend.sample_format)
        row = blk.truth[k]
        rep = _replica(prn, row, x.size)
        prompts.append((x * np.conj(rep)).reshape(-1, 4000).sum(axis=1))
    p = np.concatenate(prompts)
    return 10 * np.log10(np.mean(p.real) ** 2 / (np.var(p.real) + np.var(p.imag)) / 1e-3)


@pytest.mark.parametrize("cn0", [30.0, 40.0, 50.0])
def test_post_correlation_cn0_matches_configuration(cn0):
    prn = 13
    # receiver clock noise off: the replica follows the 10 Hz truth, TCXO phase noise would
    # show up as a power loss of the replica, not of the signal
    signals = {"prns": [prn], "cn0_overrides_dbhz": {prn: cn0}, "nav_data": False}
    gen = generator(duration_s=2.0, signals=signals, clock={"h0": 0.0, "h_2": 0.0})
    got = measured_cn0_dbhz(gen, prn, 20)
    row = gen.block(0).truth[0]
    assert row["cn0_dbhz"] == pytest.approx(cn0)
    loss = row["cn0_dbhz"] - row["cn0_filtered_dbhz"]
    assert 0.1 < loss < 0.6  # 2.5 MHz front end: REFERENCE.md 0.22–0.44 dB for 4/2 MHz bands
    assert abs(got - row["cn0_filtered_dbhz"]) < 0.5, (got, cn0, loss)
    assert abs(got - cn0) < 1.0


@pytest.mark.parametrize("prn", [5, 13, 19])
def test_truth_code_phase_and_doppler_match_noise_free_signal(prn):
    gen = generator(duration_s=0.3, signals={"noise": False, "nav_data": False, "prns": [prn]},
                    clock={"h0": 0.0, "h_2": 0.0, "drift_ppm": 0.3})
    blk = gen.block(2)
    x = decode_samples(blk.raw, "ci16")
    for k in range(1):
        row = blk.truth[k]
        # code phase: the correlation peak (parabola through ±0.1 chip) sits at the truth
        offs = np.array([-0.1, 0.0, 0.1])
        vals = []
        for d in offs:
            r = dict(zip(row.dtype.names, row.tolist(), strict=True))
            r["code_phase_chips"] = row["code_phase_chips"] + d
            vals.append(abs(np.vdot(_replica(prn, r, 4000), x[:4000])))
        a, b, _ = np.polyfit(offs, vals, 2)
        assert abs(-b / (2 * a)) < 0.01, prn
        # carrier: the residual phase of consecutive 1 ms prompts is flat (Doppler right)
        rep = _replica(prn, row, x.size)
        ph = np.unwrap(np.angle((x * np.conj(rep)).reshape(-1, 4000).sum(axis=1)))
        assert abs(ph[0]) < 0.01  # carrier phase of the truth
        assert np.ptp(ph) < 0.03, prn  # < 0.005 cycles over 100 ms: Doppler error < 0.05 Hz


def test_ionosphere_delays_code_and_advances_carrier():
    on = generator(signals={"iono": True, "tropo": False, "noise": False}).block(0).truth
    off = generator(signals={"iono": False, "tropo": False, "noise": False}).block(0).truth
    d_code = on["range_m"] - off["range_m"]
    d_carr = (on["carrier_phase_cycles"] - off["carrier_phase_cycles"]) * C_MPS / F_L1_HZ
    assert np.all(d_code > 1.0) and np.all(d_code < 30.0)  # Klobuchar daytime, slant
    np.testing.assert_allclose(d_carr, d_code, atol=1e-3)  # phase advance = group delay


def test_same_seed_same_iq_different_seed_different():
    def digest(seed):
        gen = generator(seed=seed, duration_s=0.3)
        h = hashlib.sha256()
        for blk in gen:
            h.update(blk.raw)
        return h.hexdigest()

    a, b, c = digest(7), digest(7), digest(8)
    assert a == b
    assert a != c


def test_blocks_are_independent_of_generation_order():
    gen = generator(duration_s=0.5)
    in_order = [gen.block(b).raw.copy() for b in range(5)]
    assert np.array_equal(gen.block(3).raw, in_order[3])
    fresh = generator(duration_s=0.5)
    assert np.array_equal(fresh.block(4).raw, in_order[4])


def test_quantizer_scaling_sets_noise_at_a_quarter_of_full_scale():
    gen = generator(signals={"prns": [13]})
    x = decode_samples(gen.block(0).raw, "ci16")
    assert abs(np.std(x.real) / 8191.75 - 1.0) < 0.02
    g8 = generator(frontend={"sample_format": "ci8"}, signals={"prns": [13]})
    x8 = np.frombuffer(g8.block(0).raw, np.int8)
    assert abs(np.std(x8.astype(float)) / 31.75 - 1.0) < 0.02
    assert x8.min() >= -127
    g2 = generator(frontend={"sample_format": "cpacked2"}, signals={"prns": [13]})
    x2 = decode_samples(g2.block(0).raw, "cpacked2")
    # mid-rise 2-bit codes with step 1σ: P(code = 0 or −1) = P(|x| < σ) = 68.3 %
    frac = np.mean((x2.real == 0) | (x2.real == -1))
    assert abs(frac - 0.683) < 0.01


def test_urban_echo_adds_with_its_delay_amplitude_and_phase():
    """The prompt of the direct ray (truth replica) carries the facade echo: P/P_direct =
    1 + g·R(Δτ)·exp(j2π·Δφ) with g the echo's amplitude ratio, R the code autocorrelation
    (1 − |Δτ|/chip) and Δφ its carrier phase offset (excess path and reflection flip)."""
    env = {"type": "urban-canyon", "street_width_m": 30.0, "lateral_offset_m": 8.0,
           "building_height_m": [20.0, 20.0], "gap_probability": 0.0, "shadow_fading_db": 0.0,
           "echo_loss_db": 3.0, "echo_loss_spread_db": 0.0}
    kw = dict(environment=env, clock={"h0": 0.0, "h_2": 0.0}, frontend={"bandwidth_hz": None})
    gen = generator(signals={"noise": False, "nav_data": False}, **kw)
    geo = gen.geometry.evaluate(gen.node_samples(1) / FS)
    rays, visible, _ = gen._rays(geo, 1)
    n_sat = len(gen.prns)
    usable = [int(gen.prns[rays.sat[r]]) for r in range(n_sat, rays.sat.size) if visible[rays.sat[r], 1]]
    assert usable, "the canyon should give a satellite with both the direct ray and an echo"
    for prn in usable:  # one satellite at a time: no cross-correlation with the others
        gen = generator(signals={"noise": False, "nav_data": False, "prns": [prn]}, **kw)
        geo = gen.geometry.evaluate(gen.node_samples(1) / FS)
        rays, _, _ = gen._rays(geo, 1)
        assert rays.sat.tolist() == [0, 0]
        blk = gen.block(1)
        x = decode_samples(blk.raw, "ci16")
        d_chips = (rays.code_m[1, 1] - rays.code_m[0, 1]) / C_MPS * 1.023e6
        d_phase = -F_L1_HZ * (rays.carrier_m[1, 1] - rays.carrier_m[0, 1]) / C_MPS + rays.phase_cycles[1]
        g = rays.amp[1, 1] / rays.amp[0, 1]
        assert abs(20 * np.log10(g) + 3.0) < 1e-6  # echo_loss_db
        assert 0.0 < d_chips < 0.5  # a street canyon: tens of metres of excess path
        want = 1.0 + g * (1.0 - abs(d_chips)) * np.exp(2j * np.pi * d_phase)
        p = np.vdot(_replica(prn, blk.truth[0], 4000), x[:4000]) / 4000
        got = p / (rays.amp[0, 1] * gen.quantizer.gain)
        assert abs(got - want) < 0.03, (prn, got, want, d_chips, g)  # ~1 % table interpolation loss


@pytest.mark.parametrize("fmt", ["i16", "packed2"])
def test_real_if_formats_carry_the_configured_cn0(fmt):
    """Real IF sampling (8 Msps, IF 2 MHz): √2·Re(s) + real noise keeps C/N0 (2-bit: minus its
    0.55 dB quantization loss, replaybench.dsp.quantize)."""
    from replaybench.dsp.quantize import optimum_step_sigma, quantization_loss_db

    fs, f_if, prn, cn0 = 8.0e6, 2.0e6, 13, 45.0
    gen = generator(duration_s=1.0, frontend={"sample_rate_hz": fs, "if_freq_hz": f_if, "bandwidth_hz": 3.0e6,
                                               "sample_format": fmt},
                    signals={"prns": [prn], "cn0_overrides_dbhz": {prn: cn0}, "nav_data": False},
                    clock={"h0": 0.0, "h_2": 0.0})
    osc = np.cos(2 * np.pi * f_if / fs * (np.arange(15) - 7))
    assert gen.taps.size == 15 and abs(np.sum(gen.taps * osc) - 1) < 1e-6  # unit gain at the IF
    prompts = []
    for b in range(gen.n_blocks):
        blk = gen.block(b)
        x = decode_samples(blk.raw, fmt)
        assert x.dtype == np.float32 and x.size == gen.block_samples
        row = blk.truth[0]
        t = np.arange(x.size) / fs
        fd = row["doppler_hz"]
        chips = row["code_phase_chips"] + t * 1.023e6 * (1.0 + fd / F_L1_HZ)
        code = ca_code(prn)[np.floor(np.mod(chips, 1023)).astype(np.int64)]
        phase = row["carrier_phase_cycles"] + f_if * b * 0.1 + (fd + f_if) * t
        prompts.append((x * code * np.exp(-2j * np.pi * phase)).reshape(-1, 8000).sum(axis=1))
    p = np.concatenate(prompts)
    got = 10 * np.log10(np.mean(p.real) ** 2 / (np.var(p.real) + np.var(p.imag)) / 1e-3)
    quant = quantization_loss_db(2, optimum_step_sigma(2)) if fmt == "packed2" else 0.0
    # 3 MHz band-pass at 8 Msps: ~0.2 dB of filter loss, 0.1 dB code-table interpolation
    assert abs(got - (cn0 - quant - 0.3)) < 0.5, (got, quant)
