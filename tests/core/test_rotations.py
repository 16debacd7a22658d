import numpy as np
import pytest

from replaybench.core.frames import rot_ecef_to_ned
from replaybench.core.rotations import (
    dcm_to_euler,
    euler_to_dcm,
    ned_to_ecef_dcm,
    rot_z,
    skew,
    so3_exp,
    so3_log,
)


@pytest.mark.parametrize("angle", [1e-9, 1.8e-7, 1e-5, 1e-3, 0.3, 2.5])
def test_exp_log_round_trip_keeps_relative_precision(angle):
    axis = np.array([0.3, -0.5, 0.81])
    phi = angle * axis / np.linalg.norm(axis)
    C = so3_exp(phi)
    assert np.allclose(C @ C.T, np.eye(3), atol=1e-15)
    assert np.allclose(so3_log(C), phi, rtol=1e-9, atol=0.0)


def test_exp_of_z_rotation_equals_rot_z_and_skew_is_cross_product():
    assert np.allclose(so3_exp(np.array([0.0, 0.0, 0.7])), rot_z(0.7), atol=1e-15)
    a, b = np.array([1.0, 2.0, 3.0]), np.array([-0.5, 0.2, 4.0])
    assert np.allclose(skew(a) @ b, np.cross(a, b))


def test_euler_round_trip_and_axis_conventions():
    rpy = np.array([[0.1, -0.2, 2.9], [-1.0, 0.5, -0.3]])
    C = euler_to_dcm(rpy[:, 0], rpy[:, 1], rpy[:, 2])
    assert np.allclose(dcm_to_euler(C), rpy, atol=1e-12)
    # yaw 90 deg: body x points east
    assert np.allclose(euler_to_dcm(0.0, 0.0, np.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    # pitch up 90 deg: body x points up (−down)
    assert np.allclose(euler_to_dcm(0.0, np.pi / 2, 0.0) @ [1, 0, 0], [0, 0, -1], atol=1e-15)


def test_ned_to_ecef_is_transpose_of_core_frames_rotation():
    assert np.allclose(ned_to_ecef_dcm(np.radians(45.0625), np.radians(7.6622)),
                       rot_ecef_to_ned(45.0625, 7.6622).T, atol=1e-15)
