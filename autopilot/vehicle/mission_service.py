"""Missions in the vehicle: the mission microservice wired to the model and the planner.

:class:`MissionPlanner` is what :class:`autopilot.vehicle.core.AutopilotCore` calls to plan AUTO
(the uploaded mission from an item), LOITER (a circle through the vehicle's position) and
GUIDED (go to a point, then loiter); it also owns the vehicle side of the mission protocol
(:class:`autopilot.mission.server.MissionServer`), validating every upload with the
mission model (:func:`autopilot.mission.mission_from_items`) and a trial plan, so that a
mission the vehicle could not fly is refused at upload with the reason.
"""

from __future__ import annotations

from math import atan2, degrees

from pymavlink.dialects.v20 import common as mav

from autopilot.guidance.limits import GuidanceLimits
from autopilot.guidance.planner import (
    GuidanceError,
    MissionReference,
    StartState,
    plan_goto,
    plan_loiter,
    plan_mission,
)
from autopilot.mission import GeoOrigin, Mission, MissionError, mission_from_items
from autopilot.mission.model import Loiter, Waypoint
from autopilot.mission.progress import advance, start_progress
from autopilot.mission.protocol import MissionRefused
from autopilot.mission.server import MissionServer, MissionServerSettings
from autopilot.model.vehicle import VehicleParams
from autopilot.vehicle.navigation import Navigation

# Guidance settings exposed as MAVLink parameters (id -> GuidanceLimits field).
GUIDANCE_PARAMS = {
    "GUID_CRUISE": "cruise_speed_m_s",
    "GUID_SPD_MIN": "speed_min_m_s",
    "GUID_SPD_MAX": "speed_max_m_s",
    "GUID_ACC_MAX": "accel_max_m_s2",
    "LOIT_RADIUS_M": "end_loiter_radius_m",
}


def _start(x) -> StartState:
    return StartState(x[0], x[1], x[2], max(0.0, x[3]))


class MissionNavigation(Navigation):
    """A planned reference (absolute sim time) with mission progress for AUTO, or without
    it (``mission=None``) for LOITER and GUIDED."""

    def __init__(self, ref: MissionReference, mission: Mission | None, first_item: int,
                 label: str, target: tuple[float, float] | None = None) -> None:
        super().__init__(reference=ref, t0=0.0, label=label, current_seq=first_item)
        self.plan = ref
        self.mission = mission
        self.fixed_target = target
        self.state = start_progress(mission, first_item) if mission is not None else None

    def sample(self, t: float):
        return self.plan.sample(t)

    def progress(self, t: float, x: float, y: float) -> list[int]:
        if self.mission is None or self.state is None or self.finished:
            return []
        self.state, events = advance(self.mission, self.state, t, x, y)
        if self.state.current is None:
            self.finished = True
        else:
            self.current_seq = self.state.current
        return [e.seq for e in events]

    def _item_point(self, seq: int) -> tuple[float, float] | None:
        item = self.mission.items[seq] if self.mission is not None else None
        if isinstance(item, Waypoint | Loiter):
            return item.north_m, item.east_m
        return None

    def target(self, t: float) -> tuple[float, float]:
        if self.fixed_target is not None:
            return self.fixed_target
        if self.mission is not None and not self.finished:
            point = self._item_point(self.current_seq)
            if point is not None:
                return point
        return super().target(t)

    def cross_track(self, t: float, x: float, y: float) -> float:
        """Distance (m) from the straight leg being flown (the reference's own line when
        there is none: loiters, the final circle)."""
        for leg in self.plan.legs:
            if leg.t_start_s <= t < leg.t_end_s:
                return float(leg.cross_track(x, y))
        return super().cross_track(t, x, y)

    def bearing_deg(self, t: float, x: float, y: float) -> float:
        tx, ty = self.target(t)
        return degrees(atan2(ty - y, tx - x)) % 360.0


class MissionPlanner:
    """Plans what AUTO, LOITER and GUIDED fly, and serves the mission protocol."""

    def __init__(self, vehicle: VehicleParams, limits: GuidanceLimits) -> None:
        self.vehicle = vehicle
        self.limits = limits
        self.core = None
        self.server: MissionServer | None = None

    @classmethod
    def default(cls, vehicle: VehicleParams) -> MissionPlanner:
        return cls(vehicle, GuidanceLimits.for_vehicle(vehicle))

    @staticmethod
    def param_fields() -> dict[str, str]:
        return dict(GUIDANCE_PARAMS)

    @property
    def origin(self) -> GeoOrigin:
        s = self.core.settings
        return GeoOrigin(s.origin_lat_deg, s.origin_lon_deg)

    # -- planning (called by the core) ------------------------------------------------
    def mission(self, mission: Mission, t: float, x, first_item: int, reached) -> Navigation:
        ref = plan_mission(mission, _start(x), self.limits, t0=t, first_item=first_item)
        return MissionNavigation(ref, mission, first_item, "mission")

    def loiter(self, t: float, x) -> Navigation:
        ref = plan_loiter(_start(x), self.limits, t0=t)
        circle = ref.final_loiter
        return MissionNavigation(ref, None, 0, "loiter", target=(circle.cn, circle.ce))

    def goto(self, t: float, x, target: tuple[float, float]) -> Navigation:
        ref = plan_goto(target, _start(x), self.limits, t0=t)
        return MissionNavigation(ref, None, 0, "goto", target=target)

    # -- mission protocol ------------------------------------------------------------------
    def attach(self, core) -> None:
        """Create the vehicle's MissionServer and hook it to ``core``."""
        self.core = core
        settings = MissionServerSettings(max_items=core.settings.max_mission_items)
        self.server = MissionServer(core.send, self.validate, self.on_mission, settings=settings,
                                    on_current=self.on_current, text_ids=core.text_ids)
        core.mission_server = self.server

    def validate(self, items) -> Mission | None:
        """Mission model + trial plan of an upload; raises MissionRefused with the reason."""
        if not items:
            return None
        try:
            mission = mission_from_items(items, self.origin, self.vehicle)
        except MissionError as exc:
            raise MissionRefused(exc.result, exc.index, str(exc)) from None
        x = self.core.x if self.core is not None and self.core.x is not None else (
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        try:
            plan_mission(mission, _start(x), self.limits)
        except GuidanceError as exc:
            raise MissionRefused(mav.MAV_MISSION_INVALID, None,
                                 f"cannot be flown from here: {exc}") from None
        return mission

    def on_mission(self, items, mission: Mission | None) -> None:
        core = self.core
        core.mission = mission
        core.mission_items = list(items)
        core.mission_current = 0
        core.reached = []
        if mission is None:
            core.statustext("mission cleared")
            if core.mode.name == "AUTO" and core.analytic is None:
                core.set_mode_standby_after_clear()
            return
        core.statustext(f"mission accepted: {len(items)} items")
        if core.armed and core.mode.name == "AUTO":
            core._activate(core.mode, first_item=0)

    def on_current(self, seq: int, reset: bool) -> None:
        core = self.core
        core.mission_current = seq
        core.reached = [r for r in core.reached if r < seq]
        if core.armed and core.mode.name == "AUTO" and core.mission is not None:
            core._activate(core.mode, first_item=seq)

    def executor_moved(self, seq: int | None, finished: bool, active: bool) -> None:
        """Tell the server where the executor is (for MISSION_CURRENT)."""
        if self.server is None or not self.core.mission_items:
            return
        if seq is not None and 0 <= seq < len(self.core.mission_items):
            if self.server.current_seq != seq:
                self.server.set_current(seq)
        state = (mav.MISSION_STATE_COMPLETE if finished else
                 mav.MISSION_STATE_ACTIVE if active else mav.MISSION_STATE_NOT_STARTED)
        self.server.set_mission_state(state, 1 if active or finished else 0)


__all__ = ["GUIDANCE_PARAMS", "MissionNavigation", "MissionPlanner"]
