"""Local tangent plane -> WGS84 for mission waypoints, standard library only.

A point north/east (m) of an origin, on the origin's tangent plane (NED down = 0), goes to Earth-
centred coordinates and back to latitude/longitude on the WGS84 ellipsoid, exactly (a fixed-point
iteration for the latitude): the same map as coax_model.frames.ned_to_geodetic, to < 1e-9 deg
over hundreds of metres (tests/gcs_scripts/test_geodesy.py), where a flat-earth formula would be
off by about 1 mm per 100 m. Not for points near the poles.
"""
from __future__ import annotations

import math
from typing import NamedTuple

WGS84_A_M = 6378137.0  # semi-major axis, m
WGS84_F = 1 / 298.257223563  # flattening
_E2 = WGS84_F * (2 - WGS84_F)  # first eccentricity squared


class GeoPoint(NamedTuple):
    """A WGS84 position: latitude, longitude (deg), altitude (m above the ellipsoid)."""
    lat_deg: float
    lon_deg: float
    alt_m: float


def tangent_plane_to_lat_lon(north_m: float, east_m: float, origin: GeoPoint) -> tuple[float, float]:
    """(latitude, longitude) in deg of the point north_m, east_m (m) about origin on its tangent plane."""
    lat0, lon0 = math.radians(origin.lat_deg), math.radians(origin.lon_deg)
    sl, cl, so, co = math.sin(lat0), math.cos(lat0), math.sin(lon0), math.cos(lon0)
    n0 = WGS84_A_M / math.sqrt(1 - _E2 * sl * sl)  # prime-vertical radius at the origin, m
    r = (n0 + origin.alt_m) * cl - sl * north_m  # distance from the polar axis in the origin's meridian, m
    x, y = r * co - so * east_m, r * so + co * east_m
    z = (n0 * (1 - _E2) + origin.alt_m) * sl + cl * north_m
    p = math.hypot(x, y)
    lat = math.atan2(z, p * (1 - _E2))
    for _ in range(4):  # tan(lat) = z / (p (1 - e2 N / (N + h))): ~2.5 digits a pass, 1e-13 deg below 5 km
        n = WGS84_A_M / math.sqrt(1 - _E2 * math.sin(lat) ** 2)
        h = p / math.cos(lat) - n
        lat = math.atan2(z, p * (1 - _E2 * n / (n + h)))
    return math.degrees(lat), math.degrees(math.atan2(y, x))
