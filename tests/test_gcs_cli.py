"""`auv-gcs` as a user runs it: bad files are refused before anything is sent; a mission
the vehicle refuses is reported with the reason and the old mission stays."""

import socket
import subprocess
import sys

import pytest

from gcs_tools.mission.files import MissionFileError, load_items
from tests.sitl import free_udp_port, processes


def gcs(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "gcs_tools.cli", *args],
                          capture_output=True, text=True, timeout=timeout)


BAD_FILES = {
    "bad.yaml": ("name: x\nitems:\n  - waypoint: {north_m: 10, east_m: 0\n", "line"),
    "bad_item.yaml": ("items:\n  - waypoint: {north_m: 10, east_m: 0}\n"
                      "  - waypoint: {north_m: .nan, east_m: 5}\n", "item 1"),
    "bad.plan": ('{"fileType": "Plan",\n "mission": {"items": [\n  {"type": "SimpleItem",'
                 ' "command": 16 "frame": 3}\n ]}}\n', "line 3"),
    "bad_item.plan": ('{"fileType": "Plan", "mission": {"items": ['
                      '{"type": "SimpleItem", "command": 16, "frame": 3, '
                      '"params": [0, 2, 0, null, 41.5, -70.6, 0], "autoContinue": true},'
                      '{"type": "ComplexItem", "complexItemType": "survey"}]}}', "item 1"),
    "bad.waypoints": ("QGC WPL 110\n0\t1\t3\t16\t0\t2\t0\t0\t41.5\t-70.6\t0\t1\n"
                      "1\t0\t3\t16\t0\t2\t0\t0\t41.5\n", "line 3"),
    "bad_lat.waypoints": ("QGC WPL 110\n0\t1\t3\t16\t0\t2\t0\t0\t141.5\t-70.6\t0\t1\n",
                          "latitude"),
}


@pytest.mark.parametrize("name", sorted(BAD_FILES))
@pytest.mark.slow
def test_malformed_file_is_refused_and_nothing_sent(tmp_path, name):
    text, where = BAD_FILES[name]
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(MissionFileError, match=where):
        load_items(path)
    # The command line: exit 2, the file and the place named, no datagram to the "sim".
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    sink.settimeout(0.5)
    try:
        proc = gcs("upload", str(path), "--udp", f"127.0.0.1:{sink.getsockname()[1]}",
                   "--timeout", "1")
        assert proc.returncode == 2
        assert name in proc.stderr and where in proc.stderr and "nothing was sent" in proc.stderr
        with pytest.raises(TimeoutError):
            sink.recvfrom(65535)
    finally:
        sink.close()


@pytest.mark.sitl
@pytest.mark.wallclock
def test_refused_mission_reported_and_old_mission_stays(tmp_path):
    port = free_udp_port()
    sim = ("sim.cli", ["--udp", str(port), "--speedup", "5", "--quiet"])
    ap = ("autopilot.vehicle.cli", ["--connect", f"127.0.0.1:{port}", "--quiet"])
    land = tmp_path / "land.waypoints"
    land.write_text("QGC WPL 110\n"
                    "0\t1\t3\t16\t0\t2\t0\t0\t41.5270\t-70.6731\t0\t1\n"
                    "1\t0\t3\t21\t0\t0\t0\t0\t41.5275\t-70.6731\t0\t1\n")   # NAV_LAND
    with processes(sim, ap, tmp_path=tmp_path):
        udp = f"127.0.0.1:{port}"
        ok = gcs("upload", "missions/square.yaml", "--udp", udp)
        assert ok.returncode == 0, ok.stderr
        assert "uploaded 4 items" in ok.stdout and "sent item 4/4" in ok.stderr
        refused = gcs("upload", str(land), "--udp", udp)
        assert refused.returncode == 2
        assert "MAV_MISSION_UNSUPPORTED" in refused.stderr
        assert "MAV_CMD_NAV_LAND" in refused.stderr and "item 1" in refused.stderr
        assert "keeps its previous mission" in refused.stderr
        down = gcs("download", "--udp", udp, "--quiet")
        assert down.returncode == 0, down.stderr
        lines = down.stdout.strip().splitlines()
        assert lines[0] == "QGC WPL 110" and len(lines) == 5      # still the square
        status = gcs("status", "--udp", udp)
        assert "STANDBY" in status.stdout and "of 4" in status.stdout
        bad_param = gcs("param", "set", "TSMC_PHI", "-1", "--udp", udp)
        assert bad_param.returncode == 2 and "still 0.01" in bad_param.stderr


class _Link:
    """What status_lines reads of a link: poll() and last_status."""

    def __init__(self, msgs):
        self.msgs = list(msgs)
        self.last_status = ""

    def poll(self, timeout):
        out, self.msgs = self.msgs, []
        return out


def _vehicle_msg(msg):
    from pymavlink.dialects.v20 import common as mav
    sender = mav.MAVLink(None, 1, 1)
    return sender.parse_char(msg.pack(sender))


def test_status_without_a_mission_says_none():
    from pymavlink.dialects.v20 import common as mav

    from gcs_tools.vehicle.cli import status_lines
    none = mav.MAVLink_mission_current_message(0, 0xFFFF, mav.MISSION_STATE_NO_MISSION, 0)
    lines = status_lines(_Link([_vehicle_msg(none)]), window_s=0.01)
    assert "mission   none" in lines
    active = mav.MAVLink_mission_current_message(2, 5, mav.MISSION_STATE_ACTIVE, 1)
    lines = status_lines(_Link([_vehicle_msg(active)]), window_s=0.01)
    assert "mission   item 2 of 5, active" in lines
