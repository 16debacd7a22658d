import numpy as np
import pytest

from replaybench.core.frames import geodetic_to_ecef, rot_ecef_to_ned
from replaybench.core.gravity import gravity_ecef, somigliana_gravity_mps2


def test_somigliana_matches_wgs84_equator_and_pole_values():
    # NIMA TR8350.2 Table 3.4: normal gravity at the equator and at the poles
    assert somigliana_gravity_mps2(0.0) == pytest.approx(9.7803253359, abs=1e-10)
    assert somigliana_gravity_mps2(90.0) == pytest.approx(9.8321849378, abs=1e-9)


def test_free_air_gradient_is_about_3_086e_6_per_metre():
    dg = somigliana_gravity_mps2(45.0, 0.0) - somigliana_gravity_mps2(45.0, 1000.0)
    assert dg / 1000.0 == pytest.approx(3.086e-6, rel=0.01)


@pytest.mark.parametrize("lat_deg", [0.0, 30.0, 45.0625, 60.17, 85.0])
@pytest.mark.parametrize("h_m", [0.0, 250.0, 2000.0])
def test_vector_gravity_magnitude_matches_normal_gravity(lat_deg, h_m):
    g = gravity_ecef(geodetic_to_ecef(lat_deg, 7.0, h_m))
    # J2-only attraction differs from the closed-form normal gravity by < 1.2e-4 m/s^2 (12 µg)
    assert np.linalg.norm(g) == pytest.approx(somigliana_gravity_mps2(lat_deg, h_m), abs=1.5e-4)


def test_vector_gravity_points_down_along_the_ellipsoid_normal():
    for lat in (10.0, 45.0, 70.0):
        g_ned = rot_ecef_to_ned(lat, 20.0) @ gravity_ecef(geodetic_to_ecef(lat, 20.0, 100.0))
        assert g_ned[2] > 9.7
        assert np.hypot(g_ned[0], g_ned[1]) / g_ned[2] < 2e-5  # deflection below 4 arcsec


def test_gravity_is_vectorised_over_leading_axes():
    r = geodetic_to_ecef(np.array([[10.0, 20.0], [30.0, 40.0]]), 5.0, 0.0)
    g = gravity_ecef(r)
    assert g.shape == (2, 2, 3)
    assert np.allclose(g[1, 0], gravity_ecef(r[1, 0]))
