"""Channel state machine on simulated signals: bit sync and 20 ms integration at 40 dB-Hz, tracking
kept at 25 dB-Hz with a 15 Hz PLL (REFERENCE.md: thermal jitter 15° at 26.6 dB-Hz for Bn = 15 Hz)."""

import numpy as np
import pytest

from replaybench.dsp.codes import sample_code
from replaybench.kernels import track_kernels as tk
from replaybench.receiver.acquisition import AcqResult
from replaybench.receiver.config import TrackingConfig
from replaybench.receiver.tracking.channel import BitSync, Channel, ChannelMode

FS = 2.5e6  # not commensurate with the chip rate (2.046 MHz would bias the E/L sampling)
DOPP = 1234.0


def _signal(cn0_dbhz, seconds, seed, drop_to_dbhz=None, drop_at_s=None):
    rng = np.random.default_rng(seed)
    n = int(FS * seconds)
    t = np.arange(n) / FS
    code_rate = 1.023e6 * (1 + DOPP / 1575.42e6)
    code = sample_code(11, n, FS, 0.0, code_rate)
    bit_idx = np.floor(t * code_rate / 1023 / 20).astype(np.int64)  # bits aligned on code epochs
    bits = rng.choice([-1.0, 1.0], size=bit_idx[-1] + 1)
    amp = np.full(n, np.sqrt(10 ** (cn0_dbhz / 10) / FS))  # C/N0 = A²/(σ²/fs) with σ² = 1
    if drop_to_dbhz is not None:
        amp[t >= drop_at_s] = np.sqrt(10 ** (drop_to_dbhz / 10) / FS)
    noise = (rng.standard_normal(n) + 1j * rng.standard_normal(n)) / np.sqrt(2)
    x = amp * code * bits[bit_idx] * np.exp(2j * np.pi * DOPP * t + 0.3j) + noise
    return x.astype(np.complex64)


def _track(x, cfg):
    st, par = np.zeros((1, tk.N_STATE)), np.zeros((1, tk.N_PARAM))
    ch = Channel(11, st[0], par[0], cfg, FS)
    acq = AcqResult(11, True, DOPP + 8.0, 0, 100.0, 50.0, 5.0, 40.0)  # 8 Hz off, like a fine search
    ch.start(acq, 0, 0)
    codes = tk.extended_code(1.0 - 2.0 * (sample_code(11, 1023, 1.023e6) < 0))[None, :]
    rows, tail, start, blk = [], np.zeros(0, np.complex64), 0, int(FS * 0.1)
    for b0 in range(0, x.size, blk):
        buf = np.concatenate([tail, x[b0 : b0 + blk]])
        start = b0 - tail.size
        outs, cnt = np.zeros((1, 110, tk.N_OUT)), np.zeros(1, np.int64)
        tk.track_channels(buf.view(np.float32), start, codes, st, par, outs, cnt)
        ch.consume(outs[0, : cnt[0]])
        rows.append(outs[0, : cnt[0]].copy())
        keep = int(st[0, tk.S_POS])
        tail = buf[keep - start :].copy()
    return ch, np.concatenate(rows)


def test_bit_sync_and_cn0_at_40_dbhz():
    ch, rows = _track(_signal(40.0, 2.0, 1), TrackingConfig())
    assert ch.mode == ChannelMode.TRACK_BIT
    code_period = 1023 / (1.023e6 * (1 + DOPP / 1575.42e6)) * FS
    # bit edges every 20 code periods starting at epoch 0 → offset 0
    assert ch.bit_offset == 0
    assert ch.cn0_dbhz == pytest.approx(40.0, abs=1.0)
    assert abs(rows[-1, tk.O_CARR_FREQ] - DOPP) < 2.0
    assert abs(rows[-1, tk.O_START] / code_period - round(rows[-1, tk.O_START] / code_period)) < 0.02


def test_tracking_kept_at_25_dbhz_with_a_15_hz_pll():
    """Acquired and bit-synchronised at 40 dB-Hz, then the signal fades to 25 dB-Hz for 2 s."""
    x = _signal(40.0, 3.0, 2, drop_to_dbhz=25.0, drop_at_s=1.0)
    ch, rows = _track(x, TrackingConfig(pll_bw_hz=15.0, cn0_lock_min_dbhz=20.0))
    assert ch.mode == ChannelMode.TRACK_BIT
    assert ch.cn0_dbhz == pytest.approx(25.0, abs=2.0)
    late = rows[-2000:]
    assert np.max(np.abs(late[:, tk.O_CARR_FREQ] - DOPP)) < 5.0  # no cycle slip into a false lock
    code_period = 1023 / (1.023e6 * (1 + DOPP / 1575.42e6)) * FS
    frac = late[:, tk.O_START] / code_period
    assert np.max(np.abs(frac - np.round(frac))) * 1023 < 0.15  # code error below 0.15 chip


def _bit_prompts(cn0_dbhz, n_ms, offset, seed):
    """In-phase 1-ms prompts (unit noise) with 50 bps bits whose edges fall on epochs ≡ offset mod 20."""
    rng = np.random.default_rng(seed)
    epochs = np.arange(n_ms)
    bits = rng.choice([-1.0, 1.0], size=n_ms // 20 + 2)[(epochs - offset + 20) // 20]
    return np.sqrt(2e-3 * 10 ** (cn0_dbhz / 10)) * bits + rng.normal(size=n_ms), epochs.astype(float)


def _sync_epoch(p_i, epochs, block=100):
    """(bit offset, epochs consumed) once BitSync decides, else (−1, all)."""
    bs = BitSync()
    for a in range(0, p_i.size, block):
        off = bs.update(p_i[a : a + block], epochs[a : a + block])
        if off >= 0:
            return off, a + block
    return -1, p_i.size


def test_bit_sync_at_30_dbhz_and_none_on_noise():
    # 30 dB-Hz: 8 % of the 1-ms signs are wrong, so every bin collects noise-induced changes
    for seed in range(3):
        off, used = _sync_epoch(*_bit_prompts(30.0, 6000, 7, seed))
        assert off == 7 and used <= 4000, (seed, off, used)
    for seed in range(3):
        assert _sync_epoch(*_bit_prompts(-100.0, 30_000, 7, seed))[0] == -1
