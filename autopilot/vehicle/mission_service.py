"""Missions in the vehicle: the mission state, the mission microservice and the planning.

:class:`MissionService` owns everything about the mission: the accepted mission and its
items, the executor's current item and the items reached, and the vehicle side of the
mission protocol (:class:`autopilot.mission.server.MissionServer`), which validates every
upload with the mission model (:func:`autopilot.mission.mission_from_items`) and a trial
plan, so that a mission the vehicle could not fly is refused at upload with the reason.
It plans what AUTO (the mission from an item), LOITER (a circle through the vehicle's
position, or about a given centre) and GUIDED (go to a point, then loiter) fly:
:meth:`MissionService.plan_job` takes the inputs of a plan on the caller's thread and
returns the function that makes it, to be run beside the control loop
(:mod:`autopilot.vehicle.planning`). With a planner attached, the trial plan of an upload
runs there too (the server waits for it, :class:`autopilot.mission.server.PendingVerdict`).

The vehicle (:class:`autopilot.vehicle.core.AutopilotCore`) uses it through its methods
only; what the service needs from the vehicle comes through :class:`VehicleHooks`, which
the vehicle gives to :meth:`MissionService.attach`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from math import atan2, degrees

from pymavlink.dialects.v20 import common as mav

from autopilot.guidance.bounds import check_target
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
from autopilot.mission.server import (
    MissionItem,
    MissionServer,
    MissionServerSettings,
    PendingVerdict,
)
from autopilot.model.dynamics import State
from autopilot.model.vehicle import VehicleParams
from autopilot.vehicle.flight import FlightPlan
from autopilot.vehicle.planning import PlanJob, Planner, PlanOutcome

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


class MissionFlightPlan(FlightPlan):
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
    mission_replaced(items)
        The mission in force is now ``items`` (empty after a clear): to store it.
    plan_failed(exc)
        A trial plan raised something other than a refusal (a bug): to count it.
    """

    activate_auto: Callable[[int], None]
    standby_after_clear: Callable[[], None]
    statustext: Callable[[str, int], None]
    state: Callable[[], State | None]
    origin: Callable[[], GeoOrigin]
    mission_replaced: Callable[[tuple[MissionItem, ...]], None] = field(
        default=lambda items: None)
    plan_failed: Callable[[BaseException], None] = field(default=lambda exc: None)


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
        self._send: Callable[[object], None] = lambda msg: None
        self._mission: Mission | None = None
        self._items: tuple[MissionItem, ...] = ()
        self._current = 0               # the executor's current item
        self._reached: list[int] = []
        self._planner: Planner | None = None
        self._wall = 0.0                # the last wall time the service was given

    @classmethod
    def default(cls, vehicle: VehicleParams) -> MissionService:
        return cls(vehicle, GuidanceLimits.for_vehicle(vehicle))

    @staticmethod
    def param_fields() -> dict[str, str]:
        """Guidance settings exposed as MAVLink parameters (id -> GuidanceLimits field)."""
        return dict(GUIDANCE_PARAMS)

    def attach(self, send: Callable[[object], None], hooks: VehicleHooks, text_ids: TextIds,
               max_items: int, planner: Planner | None = None) -> None:
        """Connect to the vehicle: its sender, its hooks, its STATUSTEXT ids, the largest
        mission it accepts, and the planner that makes upload trial plans beside the loop
        (None: at once, inside :meth:`handle`). Creates the MissionServer."""
        self._hooks = hooks
        self._send = send
        self._planner = planner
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

    def vehicle_reached(self, seq: int, flight: FlightPlan, sync: Callable[[], None]) -> None:
        """The vehicle flying ``flight`` reached item ``seq``: MISSION_ITEM_REACHED and a
        STATUSTEXT, the executor at the plan's next item (``sync`` tells the server where
        the executor is), MISSION_CURRENT, and "mission complete" once the plan is
        finished (it loiters at its end)."""
        self.item_reached(seq)
        self._send(self.server.mission_item_reached_msg(seq))
        self.hooks.statustext(f"waypoint {seq} reached", mav.MAV_SEVERITY_INFO)
        self.executor_at(flight.current_seq)
        sync()
        self._send(self.mission_current_msg())
        if flight.finished:
            self.hooks.statustext("mission complete, loitering at its end",
                                  mav.MAV_SEVERITY_INFO)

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
    @staticmethod
    def check_target(north_m: float, east_m: float, what: str = "target"
                     ) -> tuple[float, float]:
        """A GUIDED / DO_REPOSITION target (m, local NED) within the guidance's range limit
        (:func:`autopilot.guidance.bounds.check_target`); raises GuidanceError saying how
        far it is."""
        return check_target(north_m, east_m, what)

    def plan_job(self, kind: str, t: float, x: State, *, first_item: int | None = None,
                 target: tuple[float, float] | None = None,
                 centre: tuple[float, float] | None = None,
                 limits: GuidanceLimits | None = None) -> Callable[[], FlightPlan]:
        """The inputs of a plan, taken now; returns the function that makes it, picklable
        (a worker process may run it: it reads nothing of the service afterwards).

        ``kind`` 'auto': the mission from ``first_item`` (None: the current item); 'loiter':
        a circle through the vehicle's position, or about ``centre``; 'goto': to
        ``target``, then loiter there. From state ``x`` at sim time ``t`` (s), with
        ``limits`` (None: the service's). The function raises GuidanceError/MissionError
        (ValueError) when the plan is refused.
        """
        lim = self.limits if limits is None else limits
        start = _start(x)
        if kind == "auto":
            if self._mission is None:
                raise ValueError("no mission")
            first = self._current if first_item is None else first_item
            return partial(_plan_auto, self._mission, start, lim, t, first)
        if kind == "loiter":
            return partial(_plan_loiter, start, lim, t, centre)
        if kind == "goto":
            if target is None:
                raise ValueError("goto: no target")
            return partial(_plan_goto, start, lim, t, target)
        raise ValueError(f"plan kind {kind!r}: expected 'auto', 'loiter' or 'goto'")

    def plan_auto(self, t: float, x: State, first_item: int | None = None) -> FlightPlan:
        """AUTO: the mission from ``first_item`` (None: the current item), from state ``x``
        at sim time ``t`` (s), at once. Raises GuidanceError/MissionError (ValueError)."""
        return self.plan_job("auto", t, x, first_item=first_item)()

    def plan_loiter(self, t: float, x: State) -> FlightPlan:
        """LOITER: a circle through the vehicle's position, tangent to its heading."""
        return self.plan_job("loiter", t, x)()

    def plan_goto(self, t: float, x: State, target: tuple[float, float]) -> FlightPlan:
        """GUIDED: go to ``target`` (north, east in m), then loiter about it."""
        return self.plan_job("goto", t, x, target=target)()

    def set_limits(self, limits: GuidanceLimits) -> None:
        """New guidance limits, used from the next plan."""
        self.limits = limits

    # -- the mission protocol ---------------------------------------------------------------
    def handle(self, msg, wall: float) -> bool:
        """A MISSION_* message from a ground station; True if the server took it."""
        self._wall = wall
        return self.server.handle(msg, wall)

    def tick(self, wall: float) -> None:
        """Protocol timeouts (wall clock)."""
        self._wall = wall
        self.server.tick(wall)

    def mission_current_msg(self):
        """MISSION_CURRENT as the server builds it."""
        return self.server.mission_current_msg()

    def do_set_mission_current(self, seq: float, reset: float) -> int:
        """MAV_CMD_DO_SET_MISSION_CURRENT (param1 ``seq``, param2 ``reset``): MAV_RESULT."""
        return self.server.do_set_mission_current(seq, reset)

    def validate(self, items: tuple[MissionItem, ...]) -> object:
        """Mission model + trial plan of an upload; raises MissionRefused with the reason.

        The model is checked at once; the trial plan (from the vehicle's state) runs on the
        attached planner, and the server waits for it (a PendingVerdict), or at once
        without one. A full planner queue refuses the upload (MAV_MISSION_ERROR).
        """
        if not items:
            return None
        hooks = self.hooks
        try:
            mission = mission_from_items(items, hooks.origin(), self.vehicle)
        except MissionError as exc:
            raise MissionRefused(exc.result, exc.index, str(exc)) from None
        x = hooks.state() or (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        trial = partial(_trial_plan, mission, _start(x), self.limits)
        if self._planner is None:
            return self._verdict(trial)
        pending = PendingVerdict("trial plan")

        def done(outcome: PlanOutcome) -> None:
            verdict = self._verdict(lambda: _unwrap(outcome))
            self.server.complete_validation(pending, verdict, self._wall)
        if not self._planner.submit(PlanJob(trial, done, "upload trial plan")):
            raise MissionRefused(mav.MAV_MISSION_ERROR, None,
                                 "planner busy: upload again in a moment")
        return pending

    def _verdict(self, trial: Callable[[], Mission]) -> object:
        """The trial plan's verdict: the mission, or a MissionRefused saying why."""
        try:
            return trial()
        except GuidanceError as exc:
            return MissionRefused(mav.MAV_MISSION_INVALID, None,
                                  f"cannot be flown from here: {exc}")
        except MissionError as exc:
            return MissionRefused(exc.result, exc.index, str(exc))
        except Exception as exc:     # a planner bug: refuse, and let the vehicle count it
            self.hooks.plan_failed(exc)
            return MissionRefused(mav.MAV_MISSION_ERROR, None,
                                  f"trial plan failed: {type(exc).__name__}: {exc}")

    def restore(self, items: tuple[MissionItem, ...]) -> None:
        """Put ``items`` (a stored mission) in force without the protocol, validated as an
        upload is (model and trial plan, at once); raises MissionRefused with the reason.
        The mission is not started; no hook runs."""
        if not items:
            return
        planner, self._planner = self._planner, None
        try:
            verdict = self.validate(items)
        finally:
            self._planner = planner
        if isinstance(verdict, MissionRefused):
            raise verdict
        assert isinstance(verdict, Mission)
        self.server.install(items, verdict)
        self._mission = verdict
        self._items = self.server.items
        self._current = 0
        self._reached = []

    def _on_mission(self, items: tuple[MissionItem, ...], accepted: object) -> None:
        mission = accepted if isinstance(accepted, Mission) else None
        self._mission = mission
        self._items = tuple(items)
        self._current = 0
        self._reached = []
        hooks = self.hooks
        hooks.mission_replaced(self._items)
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


def _plan_auto(mission: Mission, start: StartState, limits: GuidanceLimits, t: float,
               first: int) -> FlightPlan:
    ref = plan_mission(mission, start, limits, t0=t, first_item=first)
    return MissionFlightPlan(ref, mission, first, "mission")


def _plan_loiter(start: StartState, limits: GuidanceLimits, t: float,
                 centre: tuple[float, float] | None) -> FlightPlan:
    ref = plan_loiter(start, limits, centre=centre, t0=t)
    circle = ref.final_loiter
    return MissionFlightPlan(ref, None, 0, "loiter", target=(circle.cn, circle.ce))


def _plan_goto(start: StartState, limits: GuidanceLimits, t: float,
               target: tuple[float, float]) -> FlightPlan:
    ref = plan_goto(target, start, limits, t0=t)
    return MissionFlightPlan(ref, None, 0, "goto", target=target)


def _trial_plan(mission: Mission, start: StartState, limits: GuidanceLimits) -> Mission:
    """The trial plan of an upload (from the vehicle's state at t = 0): the mission if it
    can be flown; raises GuidanceError otherwise."""
    plan_mission(mission, start, limits)
    return mission


def warm_up_planner() -> None:
    """A small plan (a go-to and a two-waypoint mission): imports the planner and its
    lazy dependencies and warms their caches, in a planner process before its first job."""
    limits = GuidanceLimits(speed_min_m_s=0.2, speed_max_m_s=2.5)
    start = StartState(0.0, 0.0, 0.0, 0.5)
    plan_goto((60.0, 20.0), start, limits)
    plan_mission(Mission((Waypoint(40.0, 0.0), Waypoint(40.0, 40.0))), start, limits)


def _unwrap(outcome: PlanOutcome) -> Mission:
    """The value of a finished trial plan, or its exception raised again."""
    if outcome.error is not None:
        raise outcome.error
    if outcome.cancelled:
        raise GuidanceError("trial plan cancelled")
    return outcome.value


__all__ = ["GUIDANCE_PARAMS", "MissionFlightPlan", "MissionService", "VehicleHooks",
           "warm_up_planner"]
