"""Local flat-earth conversion between NED metres and latitude/longitude about an origin.

Equirectangular approximation on the WGS-84 mean radius: adequate (< 0.1 % error) within a
few kilometres of the origin, which is the extent of a REMUS mission area.
"""

from __future__ import annotations

from math import cos, degrees, radians

EARTH_RADIUS_M = 6_371_008.8


def ned_to_latlon(north_m: float, east_m: float, lat0_deg: float, lon0_deg: float
                  ) -> tuple[float, float]:
    """(lat, lon) in degrees of the point ``north_m``, ``east_m`` from the origin."""
    lat = lat0_deg + degrees(north_m / EARTH_RADIUS_M)
    lon = lon0_deg + degrees(east_m / (EARTH_RADIUS_M * cos(radians(lat0_deg))))
    return lat, lon


def latlon_to_ned(lat_deg: float, lon_deg: float, lat0_deg: float, lon0_deg: float
                  ) -> tuple[float, float]:
    """(north, east) in metres of ``lat_deg``, ``lon_deg`` relative to the origin."""
    north = radians(lat_deg - lat0_deg) * EARTH_RADIUS_M
    east = radians(lon_deg - lon0_deg) * EARTH_RADIUS_M * cos(radians(lat0_deg))
    return north, east
