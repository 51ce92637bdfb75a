"""The scripts' tangent-plane -> WGS84 map against coax_model.frames (pymap3d)."""
import numpy as np

from coax_model.frames import Home, geodetic_to_ned, ned_to_geodetic
from gcs_scripts.geodesy import GeoPoint, tangent_plane_to_lat_lon


def test_it_matches_pymap3d_within_100_m():
    rng = np.random.default_rng(0)
    for home in (Home(), Home(-33.9, 151.2, 40.0), Home(64.1, -21.9, 2000.0)):
        origin = GeoPoint(home.lat_deg, home.lon_deg, home.alt_m)
        for north, east in [(100.0, 0.0), (0.0, 100.0), (-70.7, 70.7), *rng.uniform(-100.0, 100.0, (20, 2))]:
            lat, lon = tangent_plane_to_lat_lon(north, east, origin)
            ref_lat, ref_lon, _ = ned_to_geodetic((north, east, 0.0), home)
            assert abs(lat - ref_lat) < 1e-9 and abs(lon - ref_lon) < 1e-9
            back = geodetic_to_ned(lat, lon, home.alt_m, home)  # on the ellipsoid's height, not the plane's
            assert np.hypot(back[0] - north, back[1] - east) < 1e-3


def test_the_origin_maps_to_itself():
    origin = GeoPoint(47.397742, 8.545594, 488.0)
    lat, lon = tangent_plane_to_lat_lon(0.0, 0.0, origin)
    assert abs(lat - origin.lat_deg) < 1e-12 and abs(lon - origin.lon_deg) < 1e-12
