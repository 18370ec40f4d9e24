"""Local flat-earth conversion between NED metres and latitude/longitude about an origin.

Equirectangular approximation on a sphere of the WGS-84 mean radius R = 6 371 008.8 m::

    north = R (lat - lat0)                      (radians)
    east  = R cos(lat0) (lon - lon0)

It is exact at the origin; away from it the east scale uses cos(lat0) instead of cos(lat),
so a point d metres from the origin is misplaced by about d^2 tan(lat0) / R: 0.6 m at
2 km and 45 deg, 16 m at 10 km. That is a property of the projection, not an error of the
system, as long as simulator, autopilot and ground station use this one module (they
do). Missions are refused beyond
:data:`MAX_RANGE_M` from their origin. The inverse is exact (to rounding) for the same
origin, so a round trip lat/lon -> NED -> lat/lon returns the input.
"""

from __future__ import annotations

from math import cos, degrees, radians

EARTH_RADIUS_M = 6_371_008.8
MAX_RANGE_M = 100_000.0
DEFAULT_ORIGIN_DEG = (41.5265, -70.6731)
"""The default geodetic origin (lat, lon in degrees) of the local frame, for the sim, the
vehicle and the tools alike: off Woods Hole, where the REMUS was developed."""


def _wrap_deg(angle: float) -> float:
    """Angle difference in degrees wrapped to [-180, 180)."""
    return (angle + 180.0) % 360.0 - 180.0


def latlon_to_ned(lat_deg: float, lon_deg: float, lat0_deg: float, lon0_deg: float
                  ) -> tuple[float, float]:
    """(north, east) in metres of ``lat_deg``, ``lon_deg`` relative to the origin."""
    north = radians(lat_deg - lat0_deg) * EARTH_RADIUS_M
    east = radians(_wrap_deg(lon_deg - lon0_deg)) * EARTH_RADIUS_M * cos(radians(lat0_deg))
    return north, east


def ned_to_latlon(north_m: float, east_m: float, lat0_deg: float, lon0_deg: float
                  ) -> tuple[float, float]:
    """(lat, lon) in degrees of the point ``north_m``, ``east_m`` from the origin."""
    lat = lat0_deg + degrees(north_m / EARTH_RADIUS_M)
    lon = lon0_deg + degrees(east_m / (EARTH_RADIUS_M * cos(radians(lat0_deg))))
    return lat, _wrap_deg(lon)
