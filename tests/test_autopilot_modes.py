"""Modes in closed loop without sockets: the autopilot core flies the plant in process.

Each step the core gets the plant's state as the sim would send it, its
HIL_ACTUATOR_CONTROLS are decoded with the sim's own mapping and applied to the plant.
"""

import math

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.geo import ned_to_latlon
from autopilot.link import ids
from autopilot.link.hil import decode_controls
from autopilot.model import load_vehicle
from autopilot.vehicle.core import AutopilotCore
from autopilot.vehicle.mission_service import MissionService
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.settings import AutopilotSettings
from sim.force_plant import ForcePlant
from tests.lossy_relay import wire

GCS = mav.MAVLink(None, ids.GCS_SYSID, ids.GCS_COMPID)
DT = 0.005


class Loop:
    def __init__(self, vehicle="remus100-paper"):
        v = load_vehicle(vehicle)
        missions = MissionService.default(v)
        self.sent = []
        self.core = AutopilotCore(AutopilotSettings(guidance=missions.limits), v,
                                  self.sent.append, missions=missions, send_hil=self._hil)
        self.plant = ForcePlant(v)
        self.x = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self.k = 0
        self.tau = (0.0, 0.0)

    def _hil(self, time_usec, controls, mode, flags):
        # Each answers the current state (the failsafe's zero command: the last one).
        assert time_usec in (round(self.k * DT * 1e6), round((self.k - 1) * DT * 1e6))
        tu, tr, ok = decode_controls(controls)
        assert ok
        self.tau = (tu, tr)

    def run(self, seconds: float, until=None) -> float | None:
        """Step the loop; returns the sim time ``until(x)`` first held (None if never)."""
        for _ in range(int(round(seconds / DT))):
            px, py, psi, u, v, r = self.x
            c, s = math.cos(psi), math.sin(psi)
            self.core.on_state(round(self.k * DT * 1000), px, py, u * c - v * s, u * s + v * c,
                               (psi + math.pi) % (2 * math.pi) - math.pi, r, self.k * DT)
            self.x = self.plant.step(self.k * DT, self.x, *self.tau, DT, 4)
            self.k += 1
            if until is not None and until(self.x):
                return self.k * DT
        return None

    def gcs(self, msg):
        self.core.handle(wire(msg, ids.GCS_SYSID, ids.GCS_COMPID), self.k * DT)

    def cmd(self, command, *p):
        self.gcs(GCS.command_long_encode(1, 1, command, 0, *(list(p) + [0.0] * (7 - len(p)))))
        return [m for m in self.sent if m.get_type() == "COMMAND_ACK"][-1].result

    def texts(self):
        return [m.text for m in self.sent if m.get_type() == "STATUSTEXT"]


def near(point, radius):
    return lambda x: math.hypot(x[0] - point[0], x[1] - point[1]) <= radius


def test_guided_by_set_position_target_then_loiters_there():
    loop = Loop()
    loop.run(0.1)
    assert loop.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
    mask = 0b110111111000       # position only
    loop.gcs(GCS.set_position_target_local_ned_encode(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, mask,
                                                      30.0, 20.0, 0, 0, 0, 0, 0, 0, 0, 0, 0))
    assert loop.core.mode is Mode.GUIDED
    t = loop.run(120, until=near((30.0, 20.0), 2.0))
    assert t is not None and t < 60, loop.texts()
    assert not any("fallback" in s for s in loop.texts())
    # Then it circles the point (end-loiter radius 20 m), staying on the circle.
    loop.run(30)
    dists = []
    for _ in range(20):
        loop.run(3)
        dists.append(math.hypot(loop.x[0] - 30.0, loop.x[1] - 20.0))
    assert max(abs(d - 20.0) for d in dists) < 1.0


@pytest.mark.parametrize("frame", [mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_GLOBAL_INT,
                                   mav.MAV_FRAME_GLOBAL_RELATIVE_ALT])
@pytest.mark.slow
def test_do_reposition_goes_to_latlon_and_survives_state_loss(frame):
    """COMMAND_INT x, y are degE7 in every global frame (MAVSDK's goto_location sends
    MAV_FRAME_GLOBAL; the *_INT frames are deprecated synonyms)."""
    loop = Loop()
    loop.run(0.1)
    loop.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    s = loop.core.settings
    lat, lon = ned_to_latlon(-25.0, 40.0, s.origin_lat_deg, s.origin_lon_deg)
    loop.gcs(GCS.command_int_encode(1, 1, frame, mav.MAV_CMD_DO_REPOSITION,
                                    0, 0, -1, mav.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0,
                                    math.nan, int(round(lat * 1e7)), int(round(lon * 1e7)),
                                    0.0))
    ack = [m for m in loop.sent if m.get_type() == "COMMAND_ACK"][-1]
    assert ack.command == mav.MAV_CMD_DO_REPOSITION and ack.result == mav.MAV_RESULT_ACCEPTED
    assert loop.core.mode is Mode.GUIDED
    loop.run(10)
    # The state stops for longer than the failsafe timeout, then returns: the vehicle
    # resumes towards the same target, not towards where it was when the state stopped.
    loop.core.tick(loop.k * DT + 1.0)
    assert loop.core.state_failsafe
    t = loop.run(120, until=near((-25.0, 40.0), 2.0))
    assert t is not None, loop.texts()
    assert any("recovered" in x for x in loop.texts())


# (4, 3): PX4's AUTO.LOITER, what MAVSDK's Action.hold() sends to a generic autopilot
@pytest.mark.parametrize("mode_params", [(Mode.LOITER,), (4, 3)], ids=["loiter", "px4-hold"])
@pytest.mark.slow
def test_loiter_circles_where_it_was_entered(mode_params):
    loop = Loop()
    loop.run(0.1)
    loop.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert loop.cmd(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                    *mode_params) == mav.MAV_RESULT_ACCEPTED
    hb = [m for m in loop.sent if m.get_type() == "HEARTBEAT"][-1]
    assert hb.custom_mode == 7      # MAVProxy shows CIRCLE
    loop.run(DT)                    # planned from the next state, as every activation
    circle = loop.core.flight.plan.final_loiter
    # Through the start point, tangent to the heading: centre 20 m to the side.
    assert math.hypot(circle.cn, circle.ce) == pytest.approx(20.0, abs=1e-6)
    loop.run(60)
    worst = 0.0
    for _ in range(40):
        loop.run(2)
        worst = max(worst, abs(math.hypot(loop.x[0] - circle.cn, loop.x[1] - circle.ce) - 20))
    assert worst < 0.5


def test_standby_zeroes_and_disarm_stops():
    loop = Loop()
    loop.run(0.1)
    loop.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    loop.cmd(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, Mode.LOITER)
    loop.run(5)
    assert loop.tau != (0.0, 0.0)
    loop.cmd(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, Mode.STANDBY)
    loop.run(0.1)
    assert loop.tau == (0.0, 0.0)
    loop.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    assert not loop.core.armed and loop.core.mode is Mode.STANDBY
