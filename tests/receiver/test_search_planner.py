"""Hot-start search of weak satellites: the long search (10 ms × 8) detects 30 dB-Hz where the first
search (1 ms × 8) does not, and the planner retries predicted-visible PRNs with a back-off."""

from pathlib import Path

import numpy as np

from replaybench.core.frames import geodetic_to_ecef
from replaybench.core.gpstime import parse_gps_time
from replaybench.dsp.codes import sample_code
from replaybench.gnss.rinex import parse_nav
from replaybench.receiver.acquisition import SearchPlanner, search_prn
from replaybench.receiver.config import ReceiverConfig

REPO = Path(__file__).resolve().parents[2]
FS = 4.0e6
T_S = parse_gps_time("2022-01-01T12:00:00") / 1e9
TORINO = geodetic_to_ecef(45.0625, 7.6622, 250.0)


def _weak_signal(cn0_dbhz, dopp_hz, tau, seed, n_ms=100):
    """PRN 7 at ``cn0_dbhz`` (unit noise per complex sample: C/N0 = A²·fs/1), 50 bps bits."""
    rng = np.random.default_rng(seed)
    n = int(FS * n_ms * 1e-3)
    t = np.arange(n) / FS
    code_rate = 1.023e6 * (1 + dopp_hz / 1575.42e6)
    code = np.roll(sample_code(7, n, FS, 0.0, code_rate), tau)
    bits = np.repeat(rng.choice([-1.0, 1.0], n_ms // 20 + 1), int(FS * 0.02))[:n]
    amp = np.sqrt(10 ** (cn0_dbhz / 10) / FS)
    noise = (rng.standard_normal(n) + 1j * rng.standard_normal(n)) / np.sqrt(2)
    return (amp * code * bits * np.exp(2j * np.pi * dopp_hz * t + 0.7j) + noise).astype(np.complex64)


def test_long_search_detects_30_dbhz_that_the_first_search_misses():
    acq = ReceiverConfig().acquisition
    planner = SearchPlanner(ReceiverConfig(start="hot"), FS, {}, TORINO)
    hits, first_hits = 0, 0
    for seed in range(4):
        x = _weak_signal(30.0, 1234.0, 1500, seed)
        r = search_prn(x, FS, 7, planner.weak_cfg, 1234.0 + 40.0, acq.weak_doppler_window_hz)
        if r.detected:
            hits += 1
            assert abs(r.code_phase_samples - 1500) <= 1
            assert abs(r.doppler_hz - 1234.0) <= 15.0  # 5 Hz fine steps: the PLL pulls in without FLL
        first_hits += search_prn(x, FS, 7, acq, 1234.0 + 40.0, acq.hot_doppler_window_hz).detected
    assert hits == 4 and first_hits == 0


def test_planner_retries_visible_prns_highest_first_with_back_off():
    nav = parse_nav((REPO / "scenarios" / "data" / "brdc0010.22n").read_text())
    planner = SearchPlanner(ReceiverConfig(start="hot"), FS, {}, TORINO)
    planner.prepare_start(T_S, nav)
    due = planner._visible_missed(0, T_S, tracked=set())
    # above the horizon at 12:00 GPS in Torino, PRN 13 near the zenith first
    assert due[0] == 13 and {14, 15, 24, 30} <= set(due) and 2 not in due
    assert 13 not in planner._visible_missed(0, T_S, tracked={13})
    # missed twice at sample 0: waits 2 s·2 = 4 s; missed 9 times: the 16 s cap
    planner.weak_tried[13], planner.weak_misses[13] = 0, 2
    assert 13 not in planner._visible_missed(int(3.9 * FS), T_S, set())
    assert 13 in planner._visible_missed(int(4.0 * FS), T_S, set())
    planner.weak_misses[13] = 9
    assert 13 not in planner._visible_missed(int(15.9 * FS), T_S, set())
    assert 13 in planner._visible_missed(int(16.0 * FS), T_S, set())


def test_cold_start_never_runs_the_long_search():
    planner = SearchPlanner(ReceiverConfig(start="cold"), FS, {}, TORINO)
    x = _weak_signal(45.0, 1234.0, 1500, 0)
    found = planner.search(x, 0, T_S, set(), 8, {})
    assert [r.prn for r in found] == [7]
    assert planner.last_weak_sample == -np.inf and not planner.weak_tried
