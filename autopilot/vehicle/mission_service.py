"""Missions in the vehicle: the mission state, the mission microservice and the planning.

:class:`MissionService` owns everything about the mission: the accepted mission and its
items, the executor's current item and the items reached, and the vehicle side of the
mission protocol (:class:`autopilot.mission.server.MissionServer`), which validates every
upload with the mission model (:func:`autopilot.mission.mission_from_items`) and a trial
plan, so that a mission the vehicle could not fly is refused at upload with the reason.
It plans what AUTO (the mission from an item), LOITER (a circle through the vehicle's
position) and GUIDED (go to a point, then loiter) fly.

The vehicle (:class:`autopilot.vehicle.core.AutopilotCore`) uses it through its methods
only; what the service needs from the vehicle comes through :class:`VehicleHooks`, which
the vehicle gives to :meth:`MissionService.attach`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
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
from autopilot.link.statustext import TextIds
from autopilot.mission import GeoOrigin, Mission, MissionError, mission_from_items
from autopilot.mission.model import Loiter, Waypoint
from autopilot.mission.progress import advance, start_progress
from autopilot.mission.protocol import MissionRefused
from autopilot.mission.server import MissionItem, MissionServer, MissionServerSettings
from autopilot.model.dynamics import State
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


def _start(x: State) -> StartState:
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


@dataclass(frozen=True)
class VehicleHooks:
    """What the mission service needs from the vehicle.

    activate_auto(k)
        The mission or its current item changed: if the vehicle is armed in AUTO, plan
        AUTO again from item ``k`` (nothing otherwise).
    standby_after_clear()
        The mission was cleared: if the vehicle flies it in AUTO, stop (STANDBY), saying so.
    statustext(text, severity)
        Send a STATUSTEXT (MAV_SEVERITY).
    state()
        The vehicle's last state (x, y, psi, u, v, r), None before the first one.
    origin()
        The geodetic origin of the local frame.
    """

    activate_auto: Callable[[int], None]
    standby_after_clear: Callable[[], None]
    statustext: Callable[[str, int], None]
    state: Callable[[], State | None]
    origin: Callable[[], GeoOrigin]


class MissionService:
    """The vehicle's mission: its state, the mission protocol, and planning.

    Parameters
    ----------
    vehicle : VehicleParams
        Nominal model (mission validation: speeds the vehicle can fly).
    limits : GuidanceLimits
        Guidance limits of the plans (changed at run time with :meth:`set_limits`).
    """

    def __init__(self, vehicle: VehicleParams, limits: GuidanceLimits) -> None:
        self.vehicle = vehicle
        self.limits = limits
        self._hooks: VehicleHooks | None = None
        self._server: MissionServer | None = None
        self._mission: Mission | None = None
        self._items: tuple[MissionItem, ...] = ()
        self._current = 0               # the executor's current item
        self._reached: list[int] = []

    @classmethod
    def default(cls, vehicle: VehicleParams) -> MissionService:
        return cls(vehicle, GuidanceLimits.for_vehicle(vehicle))

    @staticmethod
    def param_fields() -> dict[str, str]:
        """Guidance settings exposed as MAVLink parameters (id -> GuidanceLimits field)."""
        return dict(GUIDANCE_PARAMS)

    def attach(self, send: Callable[[object], None], hooks: VehicleHooks, text_ids: TextIds,
               max_items: int) -> None:
        """Connect to the vehicle: its sender, its hooks, its STATUSTEXT ids, and the
        largest mission it accepts. Creates the MissionServer."""
        self._hooks = hooks
        self._server = MissionServer(send, self.validate, self._on_mission,
                                     settings=MissionServerSettings(max_items=max_items),
                                     on_current=self._on_current, text_ids=text_ids)

    @property
    def server(self) -> MissionServer:
        if self._server is None:
            raise RuntimeError("MissionService: attach() it to the vehicle first")
        return self._server

    @property
    def hooks(self) -> VehicleHooks:
        if self._hooks is None:
            raise RuntimeError("MissionService: attach() it to the vehicle first")
        return self._hooks

    # -- the mission state (read-only for the vehicle) -------------------------------------
    @property
    def mission(self) -> Mission | None:
        """The accepted mission, None when there is none."""
        return self._mission

    @property
    def has_mission(self) -> bool:
        return self._mission is not None

    @property
    def item_count(self) -> int:
        return len(self._items)

    @property
    def current(self) -> int:
        """The executor's current item."""
        return self._current

    @property
    def reached(self) -> tuple[int, ...]:
        """The items reached (MISSION_ITEM_REACHED sent), in order."""
        return tuple(self._reached)

    # -- the executor (called by the vehicle) ----------------------------------------------
    def start_from(self, seq: int) -> bool:
        """MISSION_START from item ``seq``: make it current and forget the items reached
        from it on; False (nothing changes) when there is no such item."""
        if not 0 <= seq < len(self._items):
            return False
        self._current = seq
        self._reached = [r for r in self._reached if r < seq]
        return True

    def executor_at(self, seq: int) -> None:
        """The executor's current item is now ``seq`` (a new plan, or the next item)."""
        self._current = seq

    def item_reached(self, seq: int) -> None:
        """The vehicle reached item ``seq``."""
        self._reached.append(seq)

    def executor_moved(self, finished: bool, active: bool) -> None:
        """Tell the server where the executor is (for MISSION_CURRENT): the current item,
        and whether the mission is finished or active (flown in AUTO)."""
        if self._server is None or not self._items:
            return
        seq = self._current
        if 0 <= seq < len(self._items) and self._server.current_seq != seq:
            self._server.set_current(seq)
        state = (mav.MISSION_STATE_COMPLETE if finished else
                 mav.MISSION_STATE_ACTIVE if active else mav.MISSION_STATE_NOT_STARTED)
        self._server.set_mission_state(state, 1 if active or finished else 0)

    # -- planning (called by the vehicle) ---------------------------------------------------
    def plan_auto(self, t: float, x: State, first_item: int | None = None) -> Navigation:
        """AUTO: the mission from ``first_item`` (None: the current item), from state ``x``
        at sim time ``t`` (s). Raises GuidanceError/MissionError (ValueError)."""
        if self._mission is None:
            raise ValueError("no mission")
        start = self._current if first_item is None else first_item
        ref = plan_mission(self._mission, _start(x), self.limits, t0=t, first_item=start)
        return MissionNavigation(ref, self._mission, start, "mission")

    def plan_loiter(self, t: float, x: State) -> Navigation:
        """LOITER: a circle through the vehicle's position, tangent to its heading."""
        ref = plan_loiter(_start(x), self.limits, t0=t)
        circle = ref.final_loiter
        return MissionNavigation(ref, None, 0, "loiter", target=(circle.cn, circle.ce))

    def plan_goto(self, t: float, x: State, target: tuple[float, float]) -> Navigation:
        """GUIDED: go to ``target`` (north, east in m), then loiter about it."""
        ref = plan_goto(target, _start(x), self.limits, t0=t)
        return MissionNavigation(ref, None, 0, "goto", target=target)

    def set_limits(self, limits: GuidanceLimits) -> None:
        """New guidance limits, used from the next plan."""
        self.limits = limits

    # -- the mission protocol ---------------------------------------------------------------
    def handle(self, msg, wall: float) -> bool:
        """A MISSION_* message from a ground station; True if the server took it."""
        return self.server.handle(msg, wall)

    def tick(self, wall: float) -> None:
        """Protocol timeouts (wall clock)."""
        self.server.tick(wall)

    def mission_current_msg(self):
        """MISSION_CURRENT as the server builds it."""
        return self.server.mission_current_msg()

    def do_set_mission_current(self, seq: float, reset: float) -> int:
        """MAV_CMD_DO_SET_MISSION_CURRENT (param1 ``seq``, param2 ``reset``): MAV_RESULT."""
        return self.server.do_set_mission_current(seq, reset)

    def validate(self, items: tuple[MissionItem, ...]) -> Mission | None:
        """Mission model + trial plan of an upload; raises MissionRefused with the reason."""
        if not items:
            return None
        hooks = self.hooks
        try:
            mission = mission_from_items(items, hooks.origin(), self.vehicle)
        except MissionError as exc:
            raise MissionRefused(exc.result, exc.index, str(exc)) from None
        x = hooks.state() or (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        try:
            plan_mission(mission, _start(x), self.limits)
        except GuidanceError as exc:
            raise MissionRefused(mav.MAV_MISSION_INVALID, None,
                                 f"cannot be flown from here: {exc}") from None
        return mission

    def _on_mission(self, items: tuple[MissionItem, ...], accepted: object) -> None:
        mission = accepted if isinstance(accepted, Mission) else None
        self._mission = mission
        self._items = tuple(items)
        self._current = 0
        self._reached = []
        hooks = self.hooks
        if mission is None:
            hooks.statustext("mission cleared", mav.MAV_SEVERITY_INFO)
            hooks.standby_after_clear()
            return
        hooks.statustext(f"mission accepted: {len(items)} items", mav.MAV_SEVERITY_INFO)
        hooks.activate_auto(0)

    def _on_current(self, seq: int, reset: bool) -> None:
        self._current = seq
        self._reached = [r for r in self._reached if r < seq]
        if self._mission is not None:
            self.hooks.activate_auto(seq)


__all__ = ["GUIDANCE_PARAMS", "MissionNavigation", "MissionService", "VehicleHooks"]
