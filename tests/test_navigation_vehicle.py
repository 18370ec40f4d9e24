"""The vehicle's navigation without sockets (autopilot/vehicle/navigation_step.py): the sim's
sensor datagrams (sim/sensor_link.py) parsed as they arrive and handed to the core, which
flies the same Navigator the offline runner uses; malformed messages refused and counted;
the uncertainty failsafe; the NAV_* parameters; ESTIMATOR_STATUS.
"""

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.guidance.analytic import paper_reference
from autopilot.link import ids, sensors
from autopilot.model import load_vehicle
from autopilot.navigation import AhrsSample, DvlSample, Navigator
from autopilot.vehicle.core import AutopilotCore
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.navigation_step import MAX_QUEUED
from autopilot.vehicle.settings import AutopilotSettings
from sim.sensor_link import SensorLink
from sim.truth import SensorParams, SensorSuite
from tests.lossy_relay import wire

V = load_vehicle("remus100-paper")
GCS = mav.MAVLink(None, ids.GCS_SYSID, ids.GCS_COMPID)
TYPICAL = SensorParams(position_sigma_m=0.5, position_fix_period_s=1.0, velocity_sigma_m_s=0.01,
                       heading_sigma_deg=0.5, heading_bias_deg=1.0, yaw_rate_sigma_deg_s=0.1,
                       seed=3)
PARSER = mav.MAVLink(None)


def truth(t: float) -> tuple[float, ...]:
    """A circle at 1.5 m/s, radius 75 m: (N, E, psi, u, v, r)."""
    r = 0.02
    psi = r * t
    return (75.0 * math.sin(psi), 75.0 * (1 - math.cos(psi)), psi, 1.5, 0.0, r)


class Vehicle:
    """A core with ``nav_mode`` fed states at 200 Hz (sim time ms), every message kept."""

    def __init__(self, nav_mode="ekf", analytic=True, **settings):
        self.sent = []
        self.core = AutopilotCore(AutopilotSettings(nav_mode=nav_mode, **settings), V,
                                  self.sent.append,
                                  analytic=paper_reference("line") if analytic else None)
        self.k = 0

    def datagram(self, data: bytes) -> None:
        for msg in PARSER.parse_buffer(data) or []:
            self.core.handle(msg, self.k * 0.005)

    def sensor(self, compid: int, msg) -> None:
        self.core.handle(wire(msg, ids.SIM_SYSID, compid), self.k * 0.005)

    def state(self, x) -> None:
        psi, u, v = x[2], x[3], x[4]
        c, s = math.cos(psi), math.sin(psi)
        self.core.on_state(self.k * 5, x[0], x[1], u * c - v * s, u * s + v * c, psi, x[5],
                           self.k * 0.005)
        self.k += 1

    def of_type(self, mtype):
        return [m for m in self.sent if m.get_type() == mtype]

    def texts(self):
        return [m.text for m in self.of_type("STATUSTEXT")]

    def param_set(self, name: str, value: float):
        self.core.handle(wire(GCS.param_set_encode(1, 1, name.encode(), value,
                                                   mav.MAV_PARAM_TYPE_REAL32),
                              ids.GCS_SYSID, ids.GCS_COMPID), self.k * 0.005)
        return self.of_type("PARAM_VALUE")[-1]


ENC = {c: mav.MAVLink(None, ids.SIM_SYSID, c) for c in (sensors.DVL_COMPID,
                                                        sensors.AHRS_COMPID,
                                                        sensors.FIX_COMPID)}


def odometry(**changes):
    f = sensors.encode_dvl(DvlSample(0.0, 1.5, 0.0, True, 0.01))
    f.update(changes)
    return ENC[sensors.DVL_COMPID].odometry_encode(**f)


def attitude(**changes):
    f = sensors.encode_ahrs(AhrsSample(0.0, 0.3, 0.0))
    f.update(changes)
    return ENC[sensors.AHRS_COMPID].attitude_encode(**f)


def test_the_vehicle_flies_the_navigator_of_the_messages_it_received():
    """The sim's sensor datagrams of the typical suite, parsed and handed to the core, give
    the estimate of a Navigator fed the same records directly (the offline runner's), to the
    float32 rounding of the wire."""
    link = SensorLink(TYPICAL, 0.0)
    suite = SensorSuite(TYPICAL)        # the same seed: the same records
    veh = Vehicle()
    ref = None
    worst = 0.0
    for k in range(4000):                # 20 s: 20 fixes, the bias found in part
        t = k * 0.005
        x = truth(t)
        meas, data = link.frames(k, t, x)
        assert link.frames(k, t, x) == (meas, data)     # a re-send is the same datagram
        veh.datagram(data)
        veh.state(meas)
        dvl, ahrs, fixes = suite.measure(t, x)
        if ref is None:
            ref = Navigator(None, meas[0], meas[1], t)
        if dvl is not None:
            ref.add_dvl(dvl)
        if ahrs is not None:
            ref.add_ahrs(ahrs)
        for f in fixes:
            ref.add_fix(f)
        want = ref.step(t)
        got = veh.core.x
        worst = max(worst, math.hypot(got[0] - want[0], got[1] - want[1]),
                    abs(got[2] - want[2]) * 100.0)
    nav = veh.core.navigation
    assert nav.fed_by_sensors and nav.refused == 0 and nav.dropped == 0
    assert nav.navigator is not None
    assert nav.navigator.fixes_accepted == ref.fixes_accepted == 20
    # float32 on the wire: 1.5e-7 relative of 100 m positions is 1.5e-5 m; the estimate
    # moves by at most 3e-5 m (measured 2026-12-22: 1.1e-5); 10x margin
    assert worst < 3e-4, worst


def test_malformed_sensor_messages_are_refused_counted_and_the_loop_goes_on():
    veh = Vehicle()
    bad = [
        (sensors.DVL_COMPID, odometry(child_frame_id=sensors.MAV_FRAME_LOCAL_FRD)),  # frame
        (sensors.DVL_COMPID, odometry(vx=math.inf)),
        (sensors.DVL_COMPID, odometry(vy=1e6)),
        (sensors.DVL_COMPID, odometry(time_usec=10 ** 15)),           # from the future
        (sensors.AHRS_COMPID, attitude(yaw=1e9)),
        (sensors.AHRS_COMPID, attitude(yawspeed=math.nan)),
        (sensors.AHRS_COMPID, attitude(time_boot_ms=10 ** 9)),          # from the future
        (sensors.FIX_COMPID, ENC[sensors.FIX_COMPID].global_vision_position_estimate_encode(
            10 ** 12, 1.0, 2.0, math.nan, 0.0, 0.0, 0.0, [0.25] * 21)),  # from the future
        (sensors.FIX_COMPID, ENC[sensors.FIX_COMPID].global_vision_position_estimate_encode(
            0, math.nan, 2.0, math.nan, 0.0, 0.0, 0.0, [0.25] * 21)),
        (sensors.FIX_COMPID, ENC[sensors.FIX_COMPID].global_vision_position_estimate_encode(
            0, 1e9, 2.0, math.nan, 0.0, 0.0, 0.0, [0.25] * 21)),
    ]
    for compid, msg in bad:
        veh.sensor(compid, msg)
    veh.sensor(sensors.DVL_COMPID, odometry())          # good ones among them
    veh.sensor(sensors.AHRS_COMPID, attitude())
    # a message of another type from a sensor component is not a sensor message
    veh.sensor(sensors.DVL_COMPID, ENC[sensors.DVL_COMPID].attitude_encode(0, 0, 0, 0, 0, 0, 0))
    n_hil = len(veh.of_type("HIL_ACTUATOR_CONTROLS"))
    veh.state(truth(0.0))
    nav = veh.core.navigation
    assert nav.refused == len(bad) and nav.accepted == 2
    assert len(veh.of_type("HIL_ACTUATOR_CONTROLS")) == n_hil + 1      # the step answered
    assert f"nav: {len(bad)} sensor messages refused" in veh.texts()
    assert all(math.isfinite(v) for v in veh.core.x)
    assert veh.core.handler_errors == 0
    # the count reaches the ground: NAMED_VALUE_FLOAT nav_rej
    veh.core._emit(mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT)
    rej = [m for m in veh.of_type("NAMED_VALUE_FLOAT") if m.name == "nav_rej"]
    assert rej and rej[-1].value == len(bad)


def test_a_flood_of_sensor_messages_is_bounded_per_step():
    veh = Vehicle()
    for _ in range(MAX_QUEUED + 50):
        veh.sensor(sensors.AHRS_COMPID, attitude())
    veh.state(truth(0.0))
    nav = veh.core.navigation
    assert nav.dropped == 50 and nav.accepted == MAX_QUEUED


def test_direct_navigation_ignores_sensor_messages():
    veh = Vehicle(nav_mode="direct")
    veh.sensor(sensors.AHRS_COMPID, attitude(yaw=2.0))
    veh.state(truth(0.0))
    assert veh.core.x == pytest.approx(truth(0.0), abs=1e-12)
    assert veh.core.navigation.accepted == 0 and veh.core.navigation.status() is None
    veh.core._emit(mav.MAVLINK_MSG_ID_ESTIMATOR_STATUS)
    assert not veh.of_type("ESTIMATOR_STATUS")


def _lost_dvl_run(veh: Vehicle, seconds: float, fix_until_s: float = 0.0):
    """States along the track, AHRS every step, the DVL in lock for 1 s then lost; fixes
    (exact) every second until ``fix_until_s``; returns the time of the failsafe text."""
    fired = None
    for _ in range(int(seconds / 0.005)):
        t = veh.k * 0.005
        x = truth(t)
        veh.sensor(sensors.AHRS_COMPID, ENC[sensors.AHRS_COMPID].attitude_encode(
            **sensors.encode_ahrs(AhrsSample(t, x[2], x[5]))))
        dvl = DvlSample(t, x[3], x[4], True, 0.01) if t < 1.0 else DvlSample.lost(t)
        veh.sensor(sensors.DVL_COMPID, ENC[sensors.DVL_COMPID].odometry_encode(
            **sensors.encode_dvl(dvl)))
        if veh.k % 200 == 0 and t <= fix_until_s:
            veh.sensor(sensors.FIX_COMPID, ENC[sensors.FIX_COMPID]
                       .global_vision_position_estimate_encode(**sensors.encode_fix(
                           sensors.PositionFix(t, t, x[0], x[1], 0.1))))
        veh.state(x)
        if fired is None and any(s.startswith("nav uncertainty") for s in veh.texts()):
            fired = t
    return fired


def test_the_uncertainty_failsafe_says_so_and_stops():
    """Bottom lock lost and no fixes: the held velocity's error grows (0.1 m/s per sqrt(s)),
    the uncertainty crosses NAV_POS_MAX = 2 m, a STATUSTEXT says so and the vehicle goes to
    STANDBY (the default action)."""
    veh = Vehicle()
    veh.state(truth(0.0))
    assert veh.param_set("NAV_POS_MAX", 2.0).param_value == 2.0
    veh.core.arm(True)
    assert veh.core.set_mode(Mode.AUTO) == mav.MAV_RESULT_ACCEPTED
    fired = _lost_dvl_run(veh, 30.0)
    assert fired is not None
    (text,) = [s for s in veh.texts() if s.startswith("nav uncertainty")]
    assert text.endswith(" m > NAV_POS_MAX: standby"), text
    sev = [m.severity for m in veh.of_type("STATUSTEXT") if m.text == text]
    assert sev == [mav.MAV_SEVERITY_CRITICAL]
    assert veh.core.mode is Mode.STANDBY and veh.core.flight is None
    # When: the held velocity's error (q = 0.01 m^2/s^3 per body axis) alone gives
    # P_NN + P_EE = 2 q tau^3 / 3 after the loss at 1 s, (2 m)^2 at tau = 8.43 s; the rest
    # (the exact fix at 0 s, DVL and heading noise) only adds, well under 1 m^2 of it
    # (tau >= 7.66 s). Fired at 9.31 s (2026-12-22); checks every 0.1 s.
    assert 1.0 + 7.66 < fired < 1.0 + 8.43 + 0.1, fired
    last = veh.of_type("HIL_ACTUATOR_CONTROLS")[-1]
    assert list(last.controls[:2]) == [0.0, 0.0]          # stopped


def test_the_failsafe_action_none_reports_only_and_fixes_bring_it_back():
    veh = Vehicle(nav_failsafe="none")
    veh.state(truth(0.0))
    veh.param_set("NAV_POS_MAX", 2.0)
    veh.core.arm(True)
    veh.core.set_mode(Mode.AUTO)
    _lost_dvl_run(veh, 12.0)
    assert veh.core.mode is Mode.AUTO and veh.core.navigation.uncertainty_exceeded
    _lost_dvl_run(veh, 3.0, fix_until_s=1e9)              # fixes again
    assert not veh.core.navigation.uncertainty_exceeded
    assert any(s.startswith("nav uncertainty") and s.endswith(" m within NAV_POS_MAX")
               for s in veh.texts())


def test_nav_parameters_live_or_restart():
    veh = Vehicle()
    for _ in range(10):
        veh.state(truth(veh.k * 0.005))
    nav = veh.core.navigation
    first = nav.navigator
    assert veh.param_set("NAV_FIX_GATE", 30.0).param_value == 30.0
    assert nav.navigator is first and first.params.fix_gate_chi2 == 30.0     # live
    assert veh.param_set("NAV_HDG_SIG", 1.0).param_value == 1.0
    assert nav.navigator is not first                                       # restarted
    assert nav.navigator.params.heading_sigma_deg == 1.0
    n, e = first.filter_estimate()[:2]
    assert nav.navigator.filter_estimate()[:2] == pytest.approx((n, e), abs=1e-9)
    # out of range: refused with the unchanged value echoed
    assert veh.param_set("NAV_POS_MAX", -1.0).param_value == 10.0


def test_estimator_status_carries_the_filter_status():
    veh = Vehicle()
    for _ in range(300):
        veh.state(truth(veh.k * 0.005))          # exact samples from the state
    streamed = veh.of_type("ESTIMATOR_STATUS")     # at the telemetry rate, 10 Hz
    assert len(streamed) == 15
    veh.core._emit(mav.MAVLINK_MSG_ID_ESTIMATOR_STATUS)
    es = veh.of_type("ESTIMATOR_STATUS")[-1]
    st = veh.core.navigation.status()
    assert es.flags == int(st.flags) and es.flags & mav.ESTIMATOR_POS_HORIZ_ABS
    assert es.pos_horiz_accuracy == pytest.approx(st.pos_horiz_accuracy_m, rel=1e-6)
    assert es.time_usec == (veh.k - 1) * 5000
    # exact sensors through the filter: the estimate is the state (fix sigma floor 0.1 m)
    np.testing.assert_allclose(veh.core.x[:2], truth((veh.k - 1) * 0.005)[:2], atol=0.05)
