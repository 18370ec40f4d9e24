"""Parameter ranges: every parameter has one, a PARAM_SET outside it is refused with the old
value echoed and a STATUSTEXT, and the boundary-layer step is checked across gains and
rate; the command line is held to the same ranges."""

import math
import struct

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.link import ids
from autopilot.model import load_vehicle
from autopilot.validation import ParameterError
from autopilot.vehicle.cli import build_core, build_parser
from autopilot.vehicle.core import AutopilotCore
from autopilot.vehicle.mission_service import MissionService
from autopilot.vehicle.settings import AutopilotSettings
from tests.lossy_relay import wire

GCS = mav.MAVLink(None, ids.GCS_SYSID, ids.GCS_COMPID)
V = load_vehicle("remus100-paper")


def f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


class Vehicle:
    def __init__(self):
        self.sent = []
        self.logged = []
        missions = MissionService.default(V)
        self.core = AutopilotCore(AutopilotSettings(guidance=missions.limits), V,
                                  self.sent.append, missions=missions,
                                  log=self.logged.append)

    def set(self, name: str, value: float):
        """PARAM_SET; returns (the PARAM_VALUE answer, the texts sent meanwhile)."""
        self.sent.clear()
        self.logged.clear()
        self.core.handle(wire(GCS.param_set_encode(1, 1, name.encode(), value,
                                                   mav.MAV_PARAM_TYPE_REAL32),
                              ids.GCS_SYSID, ids.GCS_COMPID), 0.0)
        (pv,) = [m for m in self.sent if m.get_type() == "PARAM_VALUE"]
        assert pv.param_id == name
        return pv.param_value, list(self.logged)

    def get(self, name: str) -> float:
        return self.core.params.get(self.core.settings, name)


def test_every_parameter_has_a_range_that_holds_its_default():
    v = Vehicle()
    for spec in v.core.params.specs:
        r = spec.range
        assert math.isfinite(r.lo) and math.isfinite(r.hi) and r.lo < r.hi, spec.name
        assert r.why, spec.name
        assert r.lo <= v.get(spec.name) <= r.hi, spec.name


def test_a_value_just_outside_the_range_is_refused_with_the_old_value():
    v = Vehicle()
    for spec in v.core.params.specs:
        r = spec.range
        step = 1.0 if spec.integer else max(abs(r.hi), abs(r.lo), 1.0) * 1e-3
        for bad in (r.lo - step, r.hi + step):
            old = v.get(spec.name)
            value, texts = v.set(spec.name, bad)
            assert value == pytest.approx(f32(old)), spec.name
            assert v.get(spec.name) == old
            assert len(texts) == 1 and texts[0].startswith(f"refused {spec.name} "), texts
            assert f"outside {r.lo:g}..{r.hi:g}" in texts[0], texts


@pytest.mark.parametrize("name, value", [("TSMC_W1", 1e6), ("FS_STATE_TMO", 1e30),
                                         ("GUID_ACC_MAX", 0.001), ("LOIT_RADIUS_M", 1e30),
                                         ("FS_GCS_TMO", 1e9), ("CTRL_RATE_HZ", 1e5)])
def test_far_out_of_range_values_are_refused(name, value):
    v = Vehicle()
    old = v.get(name)
    answer, texts = v.set(name, value)
    assert answer == pytest.approx(f32(old)) and v.get(name) == old
    assert texts and "outside" in texts[0]


def test_boundary_layer_step_checked_across_gains_and_rate():
    """W / (phi f) <= 1: with phi 0.01 at 200 Hz, TSMC_W1 2.0 is the largest taken (the
    sampled layer S_(k+1) = (1 - W dt / phi) S_k reaches 0 in one step, no sign change)."""
    v = Vehicle()
    value, texts = v.set("TSMC_W1", 2.0)
    assert value == pytest.approx(2.0) and not texts
    value, texts = v.set("TSMC_W1", 2.5)        # inside its range, crosses the layer
    assert value == pytest.approx(2.0)
    assert "W1 / (phi rate) <= 1" in texts[0]
    # ... and the rate: at 150 Hz, W1 2.0 with phi 0.01 would be 1.33
    value, texts = v.set("CTRL_RATE_HZ", 150.0)
    assert value == pytest.approx(200.0) and "W1 / (phi rate) <= 1" in texts[0]
    # NTSMC's W1 1.4 with phi 0.01 needs 140 Hz: 150 Hz is taken once TSMC_W1 is back
    v.set("TSMC_W1", 0.5)
    value, texts = v.set("CTRL_RATE_HZ", 150.0)
    assert value == pytest.approx(150.0) and not texts


def test_the_float32_of_a_bound_is_the_bound():
    v = Vehicle()
    assert f32(0.02) < 0.02
    value, texts = v.set("GUID_ACC_MAX", 0.02)  # arrives as f32(0.02) < 0.02
    assert not texts and v.get("GUID_ACC_MAX") == 0.02


def test_the_command_line_is_held_to_the_ranges():
    for argv, name in ((["--state-timeout", "30"], "FS_STATE_TMO"),
                       (["--gcs-timeout", "0.5"], "FS_GCS_TMO"),
                       (["--telem-rate-hz", "0.01"], "TELEM_RATE_HZ")):
        with pytest.raises(ParameterError, match=name):
            build_core(build_parser().parse_args(argv), send=lambda m: None,
                       log=lambda t: None)
