"""The sensors' MAVLink encoding (autopilot/link/sensors.py): records survive a round trip
through pymavlink's packing to float32 precision, and bad messages are refused."""

from __future__ import annotations

import math
import random

import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.link.sensors import (
    decode_ahrs,
    decode_dvl,
    decode_fix,
    encode_ahrs,
    encode_dvl,
    encode_fix,
)
from autopilot.navigation import AhrsSample, DvlSample, PositionFix


def _wire(name: str, fields: dict):
    """Pack a message as the sim would and parse it back as the vehicle would."""
    mav = mavlink.MAVLink(None, srcSystem=250, srcComponent=197)
    buf = getattr(mav, f"{name}_encode")(**fields).pack(mav)
    rx = mavlink.MAVLink(None)
    msgs = rx.parse_buffer(buf)
    assert msgs is not None and len(msgs) == 1
    return msgs[0]


def _f32(x: float) -> float:
    return abs(x) * 2.0 ** -23 + 1e-12


def test_round_trips_over_seeded_records():
    # float32 on the wire: each value within one float32 ulp; times to the microsecond
    # (fixes, DVL) or millisecond (AHRS).
    rng = random.Random(3)
    for _ in range(300):
        t = round(rng.uniform(0, 5000), 3)
        dvl = DvlSample(t, rng.uniform(-3, 3), rng.uniform(-1, 1), True, rng.uniform(0, 0.05))
        m = _wire("odometry", encode_dvl(dvl))
        got = decode_dvl(m.time_usec, m.child_frame_id, m.vx, m.vy, m.velocity_covariance,
                         m.quality)
        assert got is not None and got.valid and got.t_s == pytest.approx(t, abs=1e-6)
        assert got.u_m_s == pytest.approx(dvl.u_m_s, abs=_f32(dvl.u_m_s))
        assert got.v_m_s == pytest.approx(dvl.v_m_s, abs=_f32(dvl.v_m_s))
        assert got.sigma_m_s == pytest.approx(dvl.sigma_m_s, rel=1e-6, abs=1e-9)
        h = rng.uniform(-20, 20)
        ahrs = AhrsSample(t, h, rng.uniform(-1, 1))
        m = _wire("attitude", encode_ahrs(ahrs))
        got_a = decode_ahrs(m.time_boot_ms, m.yaw, m.yawspeed)
        assert got_a is not None and got_a.t_s == pytest.approx(t, abs=1e-3)
        dh = (got_a.heading_rad - h + math.pi) % (2 * math.pi) - math.pi
        assert abs(dh) < 1e-6 and -math.pi <= m.yaw <= math.pi
        fix = PositionFix(t, t + 0.5, rng.uniform(-5000, 5000), rng.uniform(-5000, 5000),
                          rng.uniform(0, 3))
        m = _wire("global_vision_position_estimate", encode_fix(fix))
        got_f = decode_fix(m.usec, m.x, m.y, m.covariance, t + 0.5)
        assert got_f is not None and got_f.t_s == pytest.approx(t, abs=1e-6)
        assert got_f.north_m == pytest.approx(fix.north_m, abs=_f32(fix.north_m))
        assert got_f.east_m == pytest.approx(fix.east_m, abs=_f32(fix.east_m))
        assert got_f.sigma_m == pytest.approx(fix.sigma_m, rel=1e-6, abs=1e-9)
        assert got_f.arrival_s == t + 0.5


def test_a_lost_lock_crosses_the_wire_as_lost():
    m = _wire("odometry", encode_dvl(DvlSample.lost(12.5, 0.01)))
    assert m.quality == -1 and math.isnan(m.vx) and m.child_frame_id == 12
    got = decode_dvl(m.time_usec, m.child_frame_id, m.vx, m.vy, m.velocity_covariance,
                     m.quality)
    assert got is not None and not got.valid and math.isnan(got.u_m_s)
    # quality -1 alone (a sender that leaves a number in vx) is a lost lock too
    got = decode_dvl(1000, 12, 0.0, 0.0, [0.0] * 21, -1)
    assert got is not None and not got.valid


@pytest.mark.parametrize("args", [
    (1000, 8, 1.0, 0.0, [0.0] * 21, 100),           # velocity not in the body frame
    (1000, 12, 99.0, 0.0, [0.0] * 21, 100),         # faster than any REMUS
    (1000, 12, math.inf, 0.0, [0.0] * 21, 100),
    (-5, 12, 1.0, 0.0, [0.0] * 21, 100),            # negative time
    (1000, 12, 1.0, 0.0, [0.0], 100),               # short covariance
    ("x", 12, 1.0, 0.0, [0.0] * 21, 100),
])
def test_bad_odometry_is_refused(args):
    assert decode_dvl(*args) is None


@pytest.mark.parametrize("args", [(10, math.nan, 0.0), (10, 100.0, 0.0), (10, 0.0, 50.0),
                                  (-1, 0.0, 0.0), (None, 0.0, 0.0)])
def test_bad_attitude_is_refused(args):
    assert decode_ahrs(*args) is None


@pytest.mark.parametrize("args", [
    (2_000_000, 1.0, 2.0, [0.0] * 21, 1.0),         # valid after it arrived
    (1_000_000, math.nan, 2.0, [0.0] * 21, 1.0),
    (1_000_000, 1e9, 2.0, [0.0] * 21, 1.0),
    (1_000_000, 1.0, 2.0, [0.0] * 3, 1.0),
])
def test_bad_fixes_are_refused(args):
    assert decode_fix(*args) is None


def test_unknown_covariance_reads_as_no_claimed_sigma():
    f = decode_fix(1_000_000, 1.0, 2.0, [math.nan] * 21, 1.5)
    assert f is not None and f.sigma_m == 0.0
    d = decode_dvl(1000, 12, 1.0, 0.0, [math.nan] * 21, 0)
    assert d is not None and d.valid and d.sigma_m_s == 0.0
