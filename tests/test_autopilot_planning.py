"""Plans made beside the control loop: the loop keeps flying, lockstep stays deterministic,
a failed or refused plan leaves the one that flies, far targets are refused.

The core flies the plant in process, as the sim would: in *lockstep* the plant steps only
once the core answered the state (the core's tick is called meanwhile, as the shell's loop
does); in *real time* the plant steps whether or not the core answered. Plans run on the
real :class:`ThreadPlanner`, slowed where a test needs it.
"""

import math
import random
import threading
import time

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.geo import DEFAULT_ORIGIN_DEG, ned_to_latlon
from autopilot.link import ids
from autopilot.link.hil import decode_controls
from autopilot.mission import GeoOrigin, mission_to_items
from autopilot.mission.model import Loiter, Mission, Waypoint
from autopilot.model import load_vehicle
from autopilot.vehicle.core import AutopilotCore
from autopilot.vehicle.mission_service import MissionService
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.planning import InlinePlanner, ProcessPlanner, ThreadPlanner
from autopilot.vehicle.settings import AutopilotSettings
from sim.force_plant import ForcePlant
from tests.lossy_relay import wire

GCS = mav.MAVLink(None, ids.GCS_SYSID, ids.GCS_COMPID)
DT = 0.005
V = load_vehicle("remus100-paper")
ORIGIN = GeoOrigin(*DEFAULT_ORIGIN_DEG)
CUSTOM = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
SQUARE = Mission((Waypoint(60, 0), Waypoint(60, 60), Waypoint(0, 60), Waypoint(0, 0)))


class Loop:
    """The core flying the plant; ``lockstep`` says whether the plant waits for answers."""

    def __init__(self, planner, lockstep=True, slow_s=None, seed=0):
        missions = MissionService.default(V)
        self.sent = []
        self.logged = []                    # whole STATUSTEXTs (and their detail lines)
        self.answers = {}                   # sim time (us) -> (tau_u, tau_r)
        extra = {} if planner is None else {"planner": planner}
        self.core = AutopilotCore(AutopilotSettings(guidance=missions.limits), V,
                                  self.sent.append, missions=missions, send_hil=self._hil,
                                  log=self.logged.append, **extra)
        self.planner = planner
        self.lockstep = lockstep
        self.plant = ForcePlant(V)
        self.x = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self.k = 0
        self.tau = (0.0, 0.0)
        self.trace = []
        self.flown = []                     # every flight plan installed, in order
        if slow_s is not None:          # every plan takes a random extra time
            rng = random.Random(seed)
            plan_job = missions.plan_job

            def slow_job(*args, **kwargs):
                work = plan_job(*args, **kwargs)
                delay = rng.uniform(0.0, slow_s)

                def slowed():
                    time.sleep(delay)
                    return work()
                return slowed
            missions.plan_job = slow_job

    def _hil(self, time_usec, controls, mode, flags):
        tu, tr, ok = decode_controls(controls)
        assert ok
        self.answers[time_usec] = (tu, tr)

    def wall(self):
        return time.monotonic()

    def step(self):
        px, py, psi, u, v, r = self.x
        c, s = math.cos(psi), math.sin(psi)
        t_us = round(self.k * DT * 1e6)
        self.core.on_state(round(self.k * DT * 1000), px, py, u * c - v * s, u * s + v * c,
                           (psi + math.pi) % (2 * math.pi) - math.pi, r, self.wall())
        if self.lockstep:
            deadline = time.monotonic() + 10.0
            while t_us not in self.answers:     # the sim waits; the shell ticks
                assert time.monotonic() < deadline, "no answer within 10 s"
                time.sleep(0.0005)
                self.core.tick(self.wall())
        if t_us in self.answers:
            self.tau = self.answers[t_us]
        flight = self.core.flight
        if flight is not None and (not self.flown or self.flown[-1] is not flight):
            self.flown.append(flight)
        self.trace.append((self.k, self.x, self.tau))
        self.x = self.plant.step(self.k * DT, self.x, *self.tau, DT, 4)
        self.k += 1

    def run(self, seconds):
        for _ in range(int(round(seconds / DT))):
            self.step()

    def gcs(self, msg):
        self.core.handle(wire(msg, ids.GCS_SYSID, ids.GCS_COMPID), self.wall())

    def cmd(self, command, *p):
        self.gcs(GCS.command_long_encode(1, 1, command, 0, *(list(p) + [0.0] * (7 - len(p)))))
        return [m for m in self.sent if m.get_type() == "COMMAND_ACK"][-1].result

    def texts(self):
        return list(self.logged)

    def param_set(self, name, value):
        self.gcs(GCS.param_set_encode(1, 1, name.encode(), value, mav.MAV_PARAM_TYPE_REAL32))

    def param_values(self, name):
        return [m.param_value for m in self.sent if m.get_type() == "PARAM_VALUE"
                and m.param_id == name]


def _script(loop):
    """Mission start, LOITER, GUIDED, a guidance parameter, set current: every kind of
    plan, each asked for between two states as a ground station would."""
    loop.core.missions.restore(tuple(mission_to_items(SQUARE, ORIGIN)))
    loop.run(0.05)
    assert loop.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
    assert loop.cmd(mav.MAV_CMD_MISSION_START) == mav.MAV_RESULT_ACCEPTED
    loop.run(8)
    assert loop.cmd(mav.MAV_CMD_DO_SET_MODE, CUSTOM, Mode.LOITER) == mav.MAV_RESULT_ACCEPTED
    loop.run(5)
    mask = 0b110111111000
    loop.gcs(GCS.set_position_target_local_ned_encode(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, mask,
                                                      30.0, 20.0, 0, 0, 0, 0, 0, 0, 0, 0, 0))
    loop.run(5)
    loop.param_set("GUID_CRUISE", 1.2)
    loop.run(3)
    assert loop.cmd(mav.MAV_CMD_DO_SET_MODE, CUSTOM, Mode.AUTO) == mav.MAV_RESULT_ACCEPTED
    loop.run(3)
    assert loop.cmd(mav.MAV_CMD_DO_SET_MISSION_CURRENT, 2) == mav.MAV_RESULT_ACCEPTED
    loop.run(4)


@pytest.fixture(scope="module")
def inline_run():
    loop = Loop(InlinePlanner())
    _script(loop)
    return loop


@pytest.mark.parametrize("where", ["thread", "process"])
@pytest.mark.slow
def test_lockstep_run_is_the_same_whatever_planning_takes(inline_run, where):
    """In lockstep the step a plan is for is held until the plan is ready: with plans on a
    thread taking random extra times, or in the shell's worker process, every state and
    every command is bit for bit the run with plans made at once."""
    inline = inline_run
    if where == "thread":
        threaded = Loop(ThreadPlanner(), slow_s=0.05, seed=3)
    else:
        threaded = Loop(ProcessPlanner())
    try:
        _script(threaded)
    finally:
        threaded.planner.close()
    assert len(inline.trace) == len(threaded.trace)
    assert inline.trace == threaded.trace
    assert inline.texts() == threaded.texts()
    assert threaded.param_values("GUID_CRUISE")[-1] == pytest.approx(1.2)
    # every kind of plan flew: AUTO, LOITER, GUIDED, the re-plan, AUTO, AUTO from item 2
    for run in (inline, threaded):
        flown = run.flown
        assert [flight.label for flight in flown] == ["mission", "loiter", "goto", "goto",
                                                      "mission", "mission"]
        assert [f.plan.t0 for f in flown] == sorted(f.plan.t0 for f in flown)
        # the GUIDED re-plan is the GUID_CRUISE check: its end loiter at the new cruise
        assert flown[2].plan.final_loiter.speed_m_s == pytest.approx(1.5)
        assert flown[3].plan.final_loiter.speed_m_s == pytest.approx(1.2)
        assert flown[3].fixed_target == (30.0, 20.0)
        # the last AUTO plan starts at item 2 (SET_MISSION_CURRENT)
        assert [p.arrival_s is None for p in flown[5].plan.items] == [True, True, False,
                                                                      False]
    assert threaded.core.mode is Mode.AUTO and threaded.core.flight is threaded.flown[-1]
    assert not any("cannot plan" in t or "internal error" in t for t in threaded.texts())


def test_real_time_loop_keeps_answering_while_a_plan_is_made():
    """In real time the sim does not wait: while a plan is being made (here held until the
    test releases it) every state after the held one is answered, with the reference that
    flew before; the new plan flies from the first step after it is ready."""
    planner = ThreadPlanner()
    loop = Loop(planner, lockstep=False)
    gate = threading.Event()
    plan_job = loop.core.missions.plan_job

    def gated(*args, **kwargs):
        work = plan_job(*args, **kwargs)

        def wait_then_plan():
            assert gate.wait(10.0)
            return work()
        return wait_then_plan
    try:
        loop.run(0.05)
        loop.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        loop.cmd(mav.MAV_CMD_DO_SET_MODE, CUSTOM, Mode.LOITER)
        loop.run(DT)                              # the LOITER plan is asked for ...
        assert planner.wait_idle(10.0)            # ... and made (no gate yet)
        loop.run(3)
        loiter = loop.core.flight
        assert loiter is not None and loop.core.mode is Mode.LOITER
        loop.core.missions.plan_job = gated
        loop.gcs(GCS.set_position_target_local_ned_encode(
            0, 1, 1, mav.MAV_FRAME_LOCAL_NED, 0b110111111000, 30.0, 20.0, 0, 0, 0, 0, 0, 0, 0,
            0, 0))
        k_asked = loop.k
        loop.run(2.0)                             # 400 states while the plan waits
        assert loop.core.mode is Mode.GUIDED and loop.core.flight is loiter
        unanswered = [k for k in range(k_asked, loop.k)
                      if round(k * DT * 1e6) not in loop.answers]
        assert unanswered == [k_asked]            # only the step the plan was asked for
        # the loiter reference flew meanwhile: the commands kept changing
        assert len({loop.answers[round(k * DT * 1e6)] for k in range(k_asked + 1, loop.k)}) > 100
        gate.set()
        assert planner.wait_idle(10.0)
        loop.run(DT)
        assert loop.core.flight is not loiter and loop.core.flight.label == "goto"
        # planned from the state it was asked at, in sim time from then
        assert loop.core.flight.plan.t0 == pytest.approx(k_asked * DT)
        assert loop.core.flight.fixed_target == (30.0, 20.0)
    finally:
        gate.set()
        planner.close()


def test_a_failed_plan_leaves_the_one_that_flies_and_its_mode():
    """A plan that fails (here: the planner raises for GUIDED) leaves LOITER flying, says
    why, and reports the mode back; never STANDBY."""
    loop = Loop(InlinePlanner())
    loop.run(0.05)
    loop.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    loop.cmd(mav.MAV_CMD_DO_SET_MODE, CUSTOM, Mode.LOITER)
    loop.run(2)
    loiter = loop.core.flight
    plan_job = loop.core.missions.plan_job

    def failing(kind, *args, **kwargs):
        if kind == "goto":
            def fail():
                raise ValueError("the goto planner is broken today")
            return fail
        return plan_job(kind, *args, **kwargs)
    loop.core.missions.plan_job = failing
    assert loop.cmd(mav.MAV_CMD_DO_SET_MODE, CUSTOM, Mode.GUIDED) == mav.MAV_RESULT_ACCEPTED
    loop.run(1)
    assert loop.core.mode is Mode.LOITER and loop.core.flight is loiter and loop.core.armed
    assert "GUIDED: cannot plan: the goto planner is broken today" in loop.texts()
    assert "mode LOITER goes on" in loop.texts()
    hb = [m for m in loop.sent if m.get_type() == "HEARTBEAT"][-1]
    assert hb.custom_mode == Mode.LOITER
    assert loop.tau != (0.0, 0.0)
    assert loop.core.handler_errors == 0          # a refusal, not a bug


def test_a_planner_exception_is_counted_and_the_flying_plan_kept():
    loop = Loop(InlinePlanner())
    loop.core.missions.restore(tuple(mission_to_items(SQUARE, ORIGIN)))
    loop.run(0.05)
    loop.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    loop.cmd(mav.MAV_CMD_MISSION_START)
    loop.run(2)
    auto = loop.core.flight

    def broken(*args, **kwargs):
        return lambda: 1 / 0
    loop.core.missions.plan_job = broken
    loop.cmd(mav.MAV_CMD_DO_SET_MODE, CUSTOM, Mode.LOITER)
    loop.run(1)
    assert loop.core.mode is Mode.AUTO and loop.core.flight is auto
    assert loop.core.handler_errors == 1
    assert any(t.startswith("internal error in LOITER plan: ZeroDivisionError")
               for t in loop.texts())


@pytest.mark.parametrize("how", ["set_position_target", "reposition"])
def test_a_target_beyond_the_range_limit_is_refused(how):
    """GUIDED to 1000 km: refused at once (DENIED / STATUSTEXT), nothing planned, the mode
    that flies goes on."""
    loop = Loop(None)
    loop.run(0.05)
    loop.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    loop.cmd(mav.MAV_CMD_DO_SET_MODE, CUSTOM, Mode.LOITER)
    loop.run(1)
    loiter = loop.core.flight
    before = len(loop.logged)
    if how == "set_position_target":
        loop.gcs(GCS.set_position_target_local_ned_encode(
            0, 1, 1, mav.MAV_FRAME_LOCAL_NED, 0b110111111000, 1e6, 0.0, 0, 0, 0, 0, 0, 0, 0,
            0, 0))
    else:
        s = loop.core.settings
        lat, lon = ned_to_latlon(1e6, 0.0, s.origin_lat_deg, s.origin_lon_deg)
        assert loop.cmd(mav.MAV_CMD_DO_REPOSITION, -1, 1, 0, math.nan, lat, lon, 0) == \
            mav.MAV_RESULT_DENIED
    texts = loop.logged[before:]
    assert len(texts) == 1 and texts[0].startswith("GUIDED refused: ")
    assert "km away: the range limit is 10 km" in texts[0]
    loop.run(0.5)
    assert loop.core.mode is Mode.LOITER and loop.core.flight is loiter


def test_upload_trial_plan_runs_beside_the_loop():
    """The trial plan of an upload runs on the planner: the loop keeps answering states,
    the uploader's re-sent last item is ignored, and the MISSION_ACK follows the plan."""
    planner = ThreadPlanner()
    loop = Loop(planner, lockstep=False)
    gate = threading.Event()
    svc = loop.core.missions
    import autopilot.vehicle.mission_service as ms
    real_plan = ms.plan_mission

    def gated_plan(*args, **kwargs):
        assert gate.wait(10.0)
        return real_plan(*args, **kwargs)
    ms.plan_mission = gated_plan
    try:
        loop.run(0.05)
        items = mission_to_items(SQUARE, ORIGIN)
        loop.gcs(GCS.mission_count_encode(1, 1, len(items), 0))
        for it in items:
            loop.gcs(it.to_int_msg(1, 1))
        loop.gcs(items[-1].to_int_msg(1, 1))      # the uploader's retry of the last item
        assert svc.server.validating
        k0 = loop.k
        loop.run(0.5)
        assert all(round(k * DT * 1e6) in loop.answers for k in range(k0, loop.k))
        assert not [m for m in loop.sent if m.get_type() == "MISSION_ACK"]
        gate.set()
        assert planner.wait_idle(10.0)
        loop.core.tick(loop.wall())
        acks = [m for m in loop.sent if m.get_type() == "MISSION_ACK"]
        assert [a.type for a in acks] == [mav.MAV_MISSION_ACCEPTED]
        assert svc.item_count == len(items)
    finally:
        ms.plan_mission = real_plan
        gate.set()
        planner.close()


def test_a_guidance_parameter_the_flying_plan_cannot_take_is_refused():
    """GUID_ACC_MAX 0.03 (inside its range) cannot fly the mission's 2.5 m loiter: refused,
    PARAM_VALUE with the old value, a STATUSTEXT saying why; AUTO flies on."""
    loop = Loop(InlinePlanner())
    tight = Mission((Waypoint(40, 0), Loiter(40, 40, 2.5, True, turns=2), Waypoint(0, 40)))
    loop.core.missions.restore(tuple(mission_to_items(tight, ORIGIN)))
    loop.run(0.05)
    loop.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    loop.cmd(mav.MAV_CMD_MISSION_START)
    loop.run(2)
    auto = loop.core.flight
    loop.param_set("GUID_ACC_MAX", 0.03)
    loop.run(0.5)
    assert loop.param_values("GUID_ACC_MAX") == [pytest.approx(0.2)]
    assert loop.core.settings.guidance.accel_max_m_s2 == pytest.approx(0.2)
    assert any(t.startswith("refused GUID_ACC_MAX 0.03: the AUTO plan cannot be flown")
               for t in loop.texts()), loop.texts()
    assert loop.core.mode is Mode.AUTO and loop.core.flight is auto
    # the same value is taken when nothing flies (the next plan then refuses to fly it)
    loop.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    loop.param_set("GUID_ACC_MAX", 0.03)
    assert loop.param_values("GUID_ACC_MAX")[-1] == pytest.approx(0.03)
