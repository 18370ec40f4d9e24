"""Limits and settings of the mission guidance, as a validated frozen dataclass.

Defaults and why (REMUS 100; the vehicle files give the speed range):

- ``cruise_speed_m_s = 1.5``: the REMUS 100's usual survey speed (about 3 knots; its
  documented range is up to 2.5 m/s, ``speed_max_m_s`` of the vehicle files).
- ``accel_max_m_s2 = 0.2``: the bound on |reference acceleration| (tangential and
  centripetal together). With the thrust limit of ``remus100-prestero`` (22 N) the surge
  acceleration left at 1.5 m/s is (22 - 8.8 * 1.5) / 31.4 = 0.28 m/s^2; 0.2 keeps a margin
  for the laws' corrections. As a lateral acceleration it allows a 16 m turn radius at
  1.5 m/s with the planning share below, about ten vehicle lengths.
- ``normal_share = 0.7``, ``tangential_share = 0.5``: the planner gives turns at most 70 %
  of ``accel_max`` (v^2/R <= 0.14 m/s^2) and speed changes at most 50 % (0.1 m/s^2), so that
  both at once stay below sqrt(0.7^2 + 0.5^2) = 86 % and the spline's smoothing of the
  curvature steps (a few per cent) cannot push the total over the limit. What remains is
  enforced by re-timing (see ``autopilot.guidance.retiming``).
- ``speed_margin_m_s = 0.05``: planned speeds stay in [speed_min + margin,
  speed_max - margin] so that spline ripple never leaves the hard range; a commanded speed
  closer to an end than that is flown at the margin.
- ``end_loiter_radius_m = 20``: larger than the 16 m the default cruise needs at
  0.7 * accel_max (:meth:`GuidanceLimits.for_vehicle`: the vehicle's smallest turn, rounded
  up, when that is larger); ``end_loiter_speed_m_s = None`` keeps the cruise speed in effect
  (reduced to sqrt(0.7 accel_max R) if the circle is too tight for it).
- ``knot_interval_s = 2``, ``knot_angle_rad = 0.4``: the spacing of the inserted knots (see
  the planner); dense enough that the spline follows the turn geometry to millimetres.

Ranges (:data:`LIMIT_RANGES`, field -> (min, max, unit, why)): every field is validated
within its range, so that any limits that validate plan within the planner's budget
(:mod:`autopilot.guidance.bounds`) or are refused with words; ``GUID_CRUISE``,
``GUID_SPD_MIN``, ``GUID_SPD_MAX``, ``GUID_ACC_MAX`` and ``LOIT_RADIUS_M`` are the
MAVLink parameters of the speeds, ``accel_max_m_s2`` and ``end_loiter_radius_m``. Besides
the ranges, the end-loiter circle must be flyable at the lowest planned speed:
``end_loiter_radius_m >= v_lo^2 / (normal_share accel_max)``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

from autopilot.mission.model import LOITER_RADIUS_MAX_M, LOITER_RADIUS_MIN_M
from autopilot.model.vehicle import VehicleParams
from autopilot.validation import (
    ParameterError,
    fail,
    from_mapping,
    load_yaml_mapping,
    require_finite,
    require_positive,
)

LIMIT_RANGES: Mapping[str, tuple[float, float, str, str]] = MappingProxyType({
    "speed_min_m_s": (0.1, 2.0, "m/s", "lowest reference speed (GUID_SPD_MIN); > 0: the laws "
                      "need a forward reference; within the vehicle's range"),
    "speed_max_m_s": (0.5, 3.0, "m/s", "highest reference speed (GUID_SPD_MAX); within the "
                      "vehicle's range (REMUS 100: 2.5 m/s)"),
    "cruise_speed_m_s": (0.5, 2.5, "m/s", "speed of the legs (GUID_CRUISE); 0.5 m/s: the "
                         "longest go-to, 20 km, fits the 12 h planning budget"),
    "accel_max_m_s2": (0.02, 2.0, "m/s^2", "bound on |reference acceleration| (GUID_ACC_MAX); "
                       "below 0.02 turns need circles over 429 m at full speed, above 2 it is "
                       "far beyond what the REMUS 100's thrust (0.3 m/s^2) can follow"),
    "jerk_max_m_s3": (1e-4, 10.0, "m/s^3", "optional bound on |reference jerk|"),
    "normal_share": (0.05, 1.0, "", "share of accel_max for turns"),
    "tangential_share": (0.05, 1.0, "", "share of accel_max for speed changes"),
    "speed_margin_m_s": (0.0, 0.5, "m/s", "planned speeds keep this distance from the ends"),
    "end_loiter_radius_m": (LOITER_RADIUS_MIN_M, LOITER_RADIUS_MAX_M, "m",
                            "radius of the end loiter (LOIT_RADIUS_M); the loiter item range "
                            "of the mission model"),
    "end_loiter_speed_m_s": (0.1, 3.0, "m/s", "speed of the end loiter; within speed_min.."
                             "speed_max"),
    "knot_interval_s": (2.0, 10.0, "s", "largest time between knots; the knot budget of a "
                        "plan is sized for 2 s"),
    "knot_angle_rad": (0.2, math.pi / 2, "rad", "largest turn between knots"),
    "max_iterations": (1, 20, "", "re-timing passes (the planner's work budget bounds them "
                       "too)"),
})
"""Range of every numeric field of :class:`GuidanceLimits`: field -> (min, max, unit,
words), both ends included; the parameter table shows them for the MAVLink parameters."""


DEFAULT_END_LOITER_RADIUS_M = 20.0


@dataclass(frozen=True)
class GuidanceLimits:
    """Speed, acceleration and loiter settings of the mission planner.

    Parameters
    ----------
    speed_min_m_s, speed_max_m_s : float
        Hard range of the reference speed (m/s); default from the vehicle
        (:meth:`for_vehicle`). The laws need a forward reference: speed_min > 0.
    cruise_speed_m_s : float
        Speed of the legs until a speed item changes it (m/s).
    accel_max_m_s2 : float
        Bound on the magnitude of the reference acceleration (m/s^2).
    jerk_max_m_s3 : float or None
        Optional bound on the magnitude of the reference jerk (m/s^3).
    normal_share, tangential_share : float
        Shares of ``accel_max`` the planner gives turns (v^2/R) and speed changes, in (0, 1].
    turn_radius_min_m : float
        No planned turn is tighter (m, >= 0; default from the vehicle, 0: none): the floor
        of the turn radii is ``max(v_lo^2 / a_n, turn_radius_min_m)``
        (:attr:`turn_radius_floor_m`).
    speed_margin_m_s : float
        Planned speeds keep this distance from the ends of the hard range (m/s).
    end_loiter_radius_m : float
        Radius of the loiter circle about the last waypoint the reference flows into (m).
    end_loiter_speed_m_s : float or None
        Its speed (m/s); None: the cruise speed in effect.
    end_loiter_clockwise : bool
        Its direction (clockwise: yaw increasing, north -> east).
    knot_interval_s, knot_angle_rad : float
        Largest time between inserted knots and largest turn angle between them.
    max_iterations : int
        Re-timing passes before the planner gives up with an error.
    """

    speed_min_m_s: float
    speed_max_m_s: float
    cruise_speed_m_s: float = 1.5
    accel_max_m_s2: float = 0.2
    jerk_max_m_s3: float | None = None
    normal_share: float = 0.7
    tangential_share: float = 0.5
    speed_margin_m_s: float = 0.05
    end_loiter_radius_m: float = 20.0     # DEFAULT_END_LOITER_RADIUS_M
    end_loiter_speed_m_s: float | None = None
    end_loiter_clockwise: bool = True
    knot_interval_s: float = 2.0
    knot_angle_rad: float = 0.4
    max_iterations: int = 12
    turn_radius_min_m: float = 0.0

    def __post_init__(self) -> None:
        require_positive(self, "speed_min_m_s", "speed_max_m_s", "cruise_speed_m_s",
                         "accel_max_m_s2", "normal_share", "tangential_share",
                         "end_loiter_radius_m", "knot_interval_s", "knot_angle_rad")
        require_finite(self, "speed_margin_m_s", "turn_radius_min_m")
        if self.speed_margin_m_s < 0:
            fail("speed_margin_m_s", "a value >= 0", self.speed_margin_m_s)
        if self.turn_radius_min_m < 0:
            fail("turn_radius_min_m", "a radius >= 0 m (0: none)", self.turn_radius_min_m)
        lo, hi = self.plan_speed_range
        if lo >= hi:
            fail("speed_min_m_s", "speed_min + margin < speed_max - margin",
                 (self.speed_min_m_s, self.speed_max_m_s, self.speed_margin_m_s))
        if not self.speed_min_m_s <= self.cruise_speed_m_s <= self.speed_max_m_s:
            fail("cruise_speed_m_s",
                 f"a speed within [{self.speed_min_m_s:g}, {self.speed_max_m_s:g}] m/s",
                 self.cruise_speed_m_s)
        for name in ("normal_share", "tangential_share"):
            if getattr(self, name) > 1.0:
                fail(name, "a share in (0, 1]", getattr(self, name))
        for name in ("jerk_max_m_s3", "end_loiter_speed_m_s"):
            if getattr(self, name) is not None:
                require_positive(self, name)
        if self.end_loiter_speed_m_s is not None and not \
                self.speed_min_m_s <= self.end_loiter_speed_m_s <= self.speed_max_m_s:
            fail("end_loiter_speed_m_s",
                 f"a speed within [{self.speed_min_m_s:g}, {self.speed_max_m_s:g}] m/s",
                 self.end_loiter_speed_m_s)
        if self.knot_angle_rad > math.pi / 2:
            fail("knot_angle_rad", "an angle in (0, pi/2]", self.knot_angle_rad)
        if not isinstance(self.max_iterations, int) or self.max_iterations < 1:
            fail("max_iterations", "an integer >= 1", self.max_iterations)
        for name, (lo_r, hi_r, unit, words) in LIMIT_RANGES.items():
            value = getattr(self, name)
            if value is not None and not lo_r <= value <= hi_r:
                fail(name, f"{lo_r:g}..{hi_r:g} {unit} ({words})".replace("  ", " "), value)
        r_min = lo * lo / self.normal_accel_m_s2
        if self.end_loiter_radius_m < r_min:
            fail("end_loiter_radius_m", f">= {r_min:.3g} m: the tightest circle at the lowest "
                 f"planned speed {lo:g} m/s with {self.normal_share:g} x accel_max "
                 f"{self.accel_max_m_s2:g} m/s^2", self.end_loiter_radius_m)

    @property
    def plan_speed_range(self) -> tuple[float, float]:
        """[speed_min + margin, speed_max - margin] (m/s): the speeds the planner uses."""
        return (self.speed_min_m_s + self.speed_margin_m_s,
                self.speed_max_m_s - self.speed_margin_m_s)

    @property
    def turn_radius_floor_m(self) -> float:
        """The tightest planned turn (m): ``max(v_lo^2 / a_n, turn_radius_min_m)``, the
        radius the lowest planned speed needs, or the vehicle's smallest turn."""
        lo = self.plan_speed_range[0]
        return max(lo * lo / self.normal_accel_m_s2, self.turn_radius_min_m)

    @property
    def normal_accel_m_s2(self) -> float:
        """Largest planned centripetal acceleration v^2/R (m/s^2)."""
        return self.normal_share * self.accel_max_m_s2

    @property
    def tangential_accel_m_s2(self) -> float:
        """Largest planned rate of change of speed (m/s^2)."""
        return self.tangential_share * self.accel_max_m_s2

    @classmethod
    def for_vehicle(cls, vehicle: VehicleParams, **overrides: Any) -> GuidanceLimits:
        """Limits with the speed range and smallest turn of ``vehicle`` (overridable) and
        the defaults.

        The cruise speed defaults to the vehicle's (``VehicleParams.cruise_speed_m_s``, the
        speed its nominal was fitted about) or 1.5 m/s, clipped into the vehicle's range; the
        end-loiter radius to 20 m, or the vehicle's smallest turn rounded up to the metre
        when that is larger. A range wider than the vehicle's, or a tighter smallest turn,
        is refused.
        """
        base: dict[str, Any] = {"speed_min_m_s": vehicle.speed_min_m_s,
                                "speed_max_m_s": vehicle.speed_max_m_s,
                                "turn_radius_min_m": vehicle.turn_radius_min_m}
        base.update(overrides)
        if "cruise_speed_m_s" not in overrides:
            cruise = 1.5 if vehicle.cruise_speed_m_s is None else vehicle.cruise_speed_m_s
            base["cruise_speed_m_s"] = min(max(cruise, base["speed_min_m_s"]),
                                           base["speed_max_m_s"])
        r_min = base["turn_radius_min_m"]
        if "end_loiter_radius_m" not in overrides and r_min > DEFAULT_END_LOITER_RADIUS_M:
            # the default end loiter is no tighter than the vehicle can turn
            base["end_loiter_radius_m"] = float(math.ceil(r_min))
        limits = cls(**base)
        if limits.speed_min_m_s < vehicle.speed_min_m_s or \
                limits.speed_max_m_s > vehicle.speed_max_m_s:
            fail("speed_min_m_s", f"a range within the vehicle's [{vehicle.speed_min_m_s:g}, "
                 f"{vehicle.speed_max_m_s:g}] m/s",
                 (limits.speed_min_m_s, limits.speed_max_m_s))
        if limits.turn_radius_min_m < vehicle.turn_radius_min_m:
            fail("turn_radius_min_m", f"a radius >= the vehicle's {vehicle.turn_radius_min_m:g} m",
                 limits.turn_radius_min_m)
        return limits

    def replace(self, **changes: Any) -> GuidanceLimits:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)


def limits_from_mapping(vehicle: VehicleParams, data: Mapping[str, Any]) -> GuidanceLimits:
    """:class:`GuidanceLimits` for ``vehicle`` with the fields of ``data`` overriding the
    defaults (unknown keys, wrong types and NaN are errors naming the field)."""
    base = GuidanceLimits.for_vehicle(vehicle)
    merged = {"speed_min_m_s": base.speed_min_m_s, "speed_max_m_s": base.speed_max_m_s,
              "cruise_speed_m_s": base.cruise_speed_m_s,
              "turn_radius_min_m": base.turn_radius_min_m, **data}
    checked = from_mapping(GuidanceLimits, merged)
    return GuidanceLimits.for_vehicle(vehicle, **{
        k: getattr(checked, k) for k in merged})


def load_limits(vehicle: VehicleParams, path: str | Path | None = None,
                section: str | None = None) -> GuidanceLimits:
    """Guidance limits for ``vehicle``, overridden by a YAML file (optionally one of its
    top-level sections). Errors name the file and the field."""
    if path is None:
        return GuidanceLimits.for_vehicle(vehicle)
    path = Path(path)
    data = load_yaml_mapping(path)
    if section is not None:
        data = data.get(section, {})
        if not isinstance(data, Mapping):
            raise ParameterError(f"{path}: section '{section}': expected a mapping")
    try:
        return limits_from_mapping(vehicle, data)
    except ParameterError as exc:
        raise ParameterError(f"{path}: {exc}") from None


__all__ = ["LIMIT_RANGES", "GuidanceLimits", "limits_from_mapping", "load_limits"]
