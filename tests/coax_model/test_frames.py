"""The frames module: z-up/FLU <-> NED/FRD, Euler angles, quaternions, geodesy."""
import numpy as np
import pytest

from coax_model import frames as fr
from coax_model.kinematics import rotation_zyx


def test_vector_maps():
    east_north_up = np.array([1.0, 2.0, 3.0])
    np.testing.assert_array_equal(fr.enu_to_ned(east_north_up), [2.0, 1.0, -3.0])
    np.testing.assert_array_equal(fr.ned_to_enu(fr.enu_to_ned(east_north_up)), east_north_up)
    np.testing.assert_array_equal(fr.flu_to_frd([1.0, 2.0, 3.0]), [1.0, -2.0, -3.0])


@pytest.mark.parametrize("phi, theta, psi", [(0.1, 0.2, 0.3), (-0.4, 0.3, 2.9), (0.0, 0.0, 0.0)])
def test_attitude_in_mavlink_frames(phi, theta, psi):
    R_wb = rotation_zyx(phi, theta, psi)
    R_nf = fr.R_ned_frd_from_R_wb(R_wb)
    roll, pitch, yaw = fr.euler_zyx_from_R(R_nf)
    assert (roll, pitch, yaw) == pytest.approx(fr.euler_ned_from_paper(phi, theta, psi), abs=1e-12)
    assert fr.euler_paper_from_ned(roll, pitch, yaw) == pytest.approx((phi, theta, fr.wrap_pi(psi)), abs=1e-12)
    # The same physical vector, body x (forward), seen in both frames.
    np.testing.assert_allclose(R_nf @ [1, 0, 0], fr.enu_to_ned(R_wb @ [1, 0, 0]), atol=1e-15)
    np.testing.assert_allclose(fr.R_from_quat(fr.quat_from_R(R_nf)), R_nf, atol=1e-12)


def test_heading_conventions():
    # Paper yaw 0 points body x east: NED heading 90 deg. Positive paper pitch tilts the nose down.
    assert fr.euler_ned_from_paper(0, 0, 0)[2] == pytest.approx(np.pi / 2)
    R = fr.R_ned_frd_from_R_wb(rotation_zyx(0, 0.2, 0))
    assert (R @ [1, 0, 0])[2] > 0  # nose below the horizon (down is +z in NED)


def test_geodesy_round_trip_and_scale():
    home = fr.Home()
    lat, lon, alt = fr.ned_to_geodetic(np.array([100.0, -50.0, -20.0]), home)
    assert lat > home.lat_deg and lon < home.lon_deg and alt == pytest.approx(508.0, abs=1e-3)
    assert (lat - home.lat_deg) * 111_200 == pytest.approx(100.0, rel=5e-3)
    np.testing.assert_allclose(fr.geodetic_to_ned(lat, lon, alt, home), [100.0, -50.0, -20.0], atol=1e-6)
