"""Local tangent plane (north, east) about a home point on the WGS-84 ellipsoid, both ways.

The SITL and the autopilot work in metres north and east of home; the GPS, mission items and
the ground station's position speak latitude/longitude. The map is the flat-earth tangent plane
whose scales are the ellipsoid's principal radii of curvature at the HOME latitude:

    north = (lat - lat0) [rad] M(lat0),   east = (lon - lon0) [rad] N(lat0) cos(lat0)

with M = a (1 - e^2) / (1 - e^2 sin^2 lat)^(3/2), N = a / sqrt(1 - e^2 sin^2 lat). Both directions
use the same radii, so a position survives the round trip SITL -> GPS message -> autopilot to
floating-point precision (the MAVLink integer 1e-7 deg adds up to 0.6 cm per axis).

Accuracy of the plane against the ellipsoid: along the north axis M frozen at lat0 errs by
0.8 mm at 1 km and 2 cm at 5 km (worst case, 45 deg); off the axes the map is equirectangular,
about 1.5e-4 relative at a few km (docs/navigation.md). Not for use beyond some tens of km or near
a pole. Pure scalar ``math``.
"""
from __future__ import annotations

import math

# WGS-84 defining constants (NIMA TR8350.2, Table 3.1).
WGS84_SEMI_MAJOR_AXIS_M = 6378137.0           # a, m
WGS84_FLATTENING = 1.0 / 298.257223563        # f, dimensionless
WGS84_ECCENTRICITY_SQ = WGS84_FLATTENING * (2.0 - WGS84_FLATTENING)   # e^2 = f (2 - f)

#: The east scale N cos(lat) vanishes at the poles; the tangent plane is refused from here, deg.
MAX_HOME_LATITUDE_DEG = 89.9

_DEG = math.pi / 180.0


def principal_radii(lat_deg: float) -> tuple[float, float]:
    """Meridian and prime-vertical radii of curvature (M, N) of WGS-84 at a latitude, m."""
    if not (-90.0 <= lat_deg <= 90.0):
        raise ValueError(f"latitude must be in [-90, 90] deg, got {lat_deg!r}")
    sin_lat = math.sin(math.radians(lat_deg))
    w_sq = 1.0 - WGS84_ECCENTRICITY_SQ * sin_lat * sin_lat
    prime_vertical = WGS84_SEMI_MAJOR_AXIS_M / math.sqrt(w_sq)
    meridian = prime_vertical * (1.0 - WGS84_ECCENTRICITY_SQ) / w_sq
    return meridian, prime_vertical


def tangent_plane_scales(home_lat_deg: float) -> tuple[float, float]:
    """Metres per radian of latitude and of longitude at home: M(lat0) and N(lat0) cos(lat0).

    Raises ValueError if the latitude is not finite or within 0.1 deg of a pole."""
    if not math.isfinite(home_lat_deg) or abs(home_lat_deg) >= MAX_HOME_LATITUDE_DEG:
        raise ValueError(f"home latitude {home_lat_deg!r} deg is not usable for a tangent plane "
                         f"(must be finite with |lat| < {MAX_HOME_LATITUDE_DEG} deg)")
    meridian, prime_vertical = principal_radii(home_lat_deg)
    return meridian, prime_vertical * math.cos(math.radians(home_lat_deg))


def metres_per_degree(home_lat_deg: float) -> tuple[float, float]:
    """Metres per degree of latitude and of longitude at home (:func:`tangent_plane_scales` in
    m/deg)."""
    north_scale, east_scale = tangent_plane_scales(home_lat_deg)
    return north_scale * _DEG, east_scale * _DEG


def wrap_longitude_deg(lon_deg: float) -> float:
    """A longitude, or a longitude difference, wrapped to [-180, 180) deg."""
    return (lon_deg + 180.0) % 360.0 - 180.0


def geodetic_to_ned(lat_deg: float, lon_deg: float,
                    home_lat_deg: float, home_lon_deg: float) -> tuple[float, float]:
    """Latitude/longitude (deg) to metres (north, east) of home; works across the antimeridian."""
    north_scale, east_scale = tangent_plane_scales(home_lat_deg)
    delta_lat_rad = math.radians(lat_deg - home_lat_deg)
    delta_lon_rad = math.radians(wrap_longitude_deg(lon_deg - home_lon_deg))
    return delta_lat_rad * north_scale, delta_lon_rad * east_scale


def ned_to_geodetic(north: float, east: float,
                    home_lat_deg: float, home_lon_deg: float) -> tuple[float, float]:
    """Metres (north, east) of home to (latitude, longitude) in deg, the longitude wrapped to
    [-180, 180); the inverse of :func:`geodetic_to_ned`."""
    north_m_per_deg, east_m_per_deg = metres_per_degree(home_lat_deg)
    if not math.isfinite(home_lon_deg):
        raise ValueError(f"home longitude must be finite, got {home_lon_deg!r}")
    return (home_lat_deg + north / north_m_per_deg,
            wrap_longitude_deg(home_lon_deg + east / east_m_per_deg))
