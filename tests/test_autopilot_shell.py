"""The process shell survives an exception raised while one input is handled: it prints
the traceback on stderr, the core counts it (NAMED_VALUE_FLOAT ``hdl_err``) and says so
(STATUSTEXT), and the next input is handled as usual."""

from pymavlink.dialects.v20 import common as mav

from autopilot.guidance.analytic import paper_reference
from autopilot.link import ids
from autopilot.model import load_vehicle
from autopilot.vehicle.cli import guarded, serve_datagram
from autopilot.vehicle.core import AutopilotCore
from autopilot.vehicle.settings import AutopilotSettings

GCS = mav.MAVLink(None, ids.GCS_SYSID, ids.GCS_COMPID)
SIM = mav.MAVLink(None, ids.SIM_SYSID, 191)


def core_and_sent():
    sent, hil = [], []
    core = AutopilotCore(AutopilotSettings(), load_vehicle("remus100-paper"), sent.append,
                         analytic=paper_reference("line"), send_hil=lambda *a: hil.append(a))
    return core, sent, hil


def decoder():
    parser = mav.MAVLink(None)
    parser.robust_parsing = True
    return lambda data: parser.parse_buffer(data) or []


def datagram(*msgs, sender=GCS) -> bytes:
    out = b""
    for m in msgs:
        out += m.pack(sender)
        sender.seq = (sender.seq + 1) % 256
    return out


def state_datagram(t_ms: int) -> bytes:
    return datagram(SIM.local_position_ned_encode(t_ms, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
                    SIM.attitude_encode(t_ms, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), sender=SIM)


def test_an_exception_in_one_message_is_reported_counted_and_the_next_is_handled(capsys):
    core, sent, hil = core_and_sent()

    def explode(msg, wall):
        raise RuntimeError("handler bug")
    core.dispatcher.handlers["PARAM_REQUEST_LIST"] = explode    # a handler with a bug
    data = datagram(GCS.param_request_list_encode(1, 1),
                    GCS.param_request_read_encode(1, 1, b"TSMC_W1", -1))
    assert serve_datagram(core, decoder(), data, lambda: 0.0) is False
    # the second message of the same datagram was answered
    assert [m.param_id for m in sent if m.get_type() == "PARAM_VALUE"] == ["TSMC_W1"]
    assert core.handler_errors == 1
    texts = [m for m in sent if m.get_type() == "STATUSTEXT"]
    assert texts and texts[0].severity == mav.MAV_SEVERITY_ERROR
    assert texts[0].text.startswith("internal error in PARAM_REQUEST_LIST: RuntimeError")
    err = capsys.readouterr().err
    assert "exception in PARAM_REQUEST_LIST" in err and "Traceback" in err
    assert "RuntimeError: handler bug" in err


def test_an_exception_in_a_state_still_answers_it_and_hdl_err_is_streamed():
    core, sent, hil = core_and_sent()
    assert serve_datagram(core, decoder(), state_datagram(0), lambda: 0.0) is True
    assert len(hil) == 1

    def explode(*args):
        raise ValueError("step bug")
    real = core.control
    core.control = explode
    assert serve_datagram(core, decoder(), state_datagram(5), lambda: 0.005) is True
    # lockstep goes on: state 5 ms is answered (with the last command)
    assert [h[0] for h in hil] == [0, 5000]
    core.control = real
    sent.clear()
    for k in range(2, 40):
        serve_datagram(core, decoder(), state_datagram(5 * k), lambda k=k: 0.005 * k)
    values = [m.value for m in sent if m.get_type() == "NAMED_VALUE_FLOAT"
              and m.name == "hdl_err"]
    assert values and set(values) == {1.0}
    assert len(hil) == 40


def test_guarded_tick_and_a_failing_report_do_not_raise(capsys):
    core, sent, hil = core_and_sent()

    def explode(wall):
        raise KeyError("tick bug")
    assert guarded(core, "tick", explode, 0.0) is False
    assert core.handler_errors == 1

    def bad_report(where, exc):
        raise RuntimeError("report bug")
    core.handler_failed = bad_report
    assert guarded(core, "tick", explode, 0.0) is False
    err = capsys.readouterr().err
    assert "KeyError: 'tick bug'" in err and "RuntimeError: report bug" in err
