"""A cold-started fusion mode's filter sees only the ephemerides the receiver has decoded."""

from pathlib import Path

from replaybench.gnss.rinex import read_nav
from replaybench.receiver.config import ReceiverConfig
from replaybench.receiver.fusion.gnss_updates import SatelliteSource
from replaybench.receiver.registry import DecodedNav
from replaybench.receiver.scalar import ScalarReceiver

NAV = Path(__file__).resolve().parents[3] / "scenarios" / "data" / "brdc0010.22n"


def test_decoded_nav_is_a_live_view_of_the_receiver():
    nav = read_nav(NAV)
    t = nav.gps[0].t_toe_gps_s
    rx = ScalarReceiver(ReceiverConfig(start="cold"), 4.0e6, nav=nav)
    assert rx.iono is None and rx.ephs == {}  # a cold start takes nothing from /nav
    source = SatelliteSource(DecodedNav(rx))
    prn = nav.gps[0].prn
    assert source.ephemeris(prn, t) is None and source.iono() is None
    rx.ephs[prn] = nav.select(prn, t)  # decoded from subframes 1-3
    rx.iono = (nav.iono_alpha, nav.iono_beta)  # decoded from subframe 4 page 18
    assert source.ephemeris(prn, t + 1.0) is rx.ephs[prn]
    assert source.iono() == (nav.iono_alpha, nav.iono_beta)


def test_hot_and_warm_starts_use_the_recording_nav():
    nav = read_nav(NAV)
    rx = ScalarReceiver(ReceiverConfig(start="warm"), 4.0e6, nav=nav)
    assert rx.iono == (nav.iono_alpha, nav.iono_beta)
