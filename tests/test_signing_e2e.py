"""Signed MAVLink 2 links over real loopback processes.

auv-sim and auv-autopilot share a key file; ground stations with the key (ours,
pymavlink's setup_signing, MAVProxy's `signing key PASSPHRASE`) command the vehicle, and
everything else (no key, another key, a signed packet sent again, an unsigned actuator
command to the sim) changes nothing and is reported. What "changes nothing" means is read
back by a second, signed ground station from the vehicle's own telemetry: heartbeat mode
and armed flag, a parameter's value, the mission downloaded.
"""

from __future__ import annotations

import math
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.link import fastcodec, hil, ids
from autopilot.link.signing.clock import SigningClock
from autopilot.link.signing.signer import Signer
from autopilot.link.statustext import Reassembler
from autopilot.vehicle.modes import Mode
from gcs_tools.mission.client import clear_blocking, download_blocking, upload_blocking
from gcs_tools.mission.files import load_items
from gcs_tools.signing.keys import key_from_passphrase, mavproxy_command, new_key, write_key
from tests.sitl import Gcs, free_udp_port, module_cmd, processes

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "missions" / "square.yaml"
PARAM = "LOIT_RADIUS_M"
ARM = mav.MAV_CMD_COMPONENT_ARM_DISARM
SET_MODE = mav.MAV_CMD_DO_SET_MODE
CUSTOM = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED


@pytest.fixture
def key_file(tmp_path):
    return write_key(tmp_path / "run.key", new_key())


def _key(path: Path) -> bytes:
    return bytes.fromhex(path.read_text().strip())


def _specs(port: int, key_file: Path, sim_args=()) -> tuple:
    sim = ("sim.cli", ["--udp", str(port), "--signing-key", str(key_file), "--quiet",
                       *sim_args])
    ap = ("autopilot.vehicle.cli", ["--connect", f"127.0.0.1:{port}", "--signing-key",
                                    str(key_file), "--quiet"])
    return sim, ap


def _ready(gcs: Gcs) -> None:
    """Wait until the vehicle is up and has a state from the sim (arming needs one)."""
    assert gcs.wait_vehicle(15) is not None, "no vehicle heartbeat"
    assert gcs.wait_type("LOCAL_POSITION_NED", 15) is not None, "no vehicle state"


def _vehicle_state(gcs: Gcs, timeout: float = 5.0) -> tuple[bool, int]:
    """(armed, custom_mode) from the vehicle's next heartbeat received from now on (what
    already waits in the socket is read and dropped first)."""
    gcs.poll(0.0)
    gcs.backlog.clear()
    hb = gcs.wait_type("HEARTBEAT", timeout,
                       where=lambda m: m.get_srcComponent() == ids.VEHICLE_COMPID)
    assert hb is not None, "no heartbeat from the vehicle"
    return bool(hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED), hb.custom_mode


def _texts(gcs: Gcs, words: str, timeout: float) -> str | None:
    """The first whole text (chunks reassembled) from the vehicle or the sim containing
    ``words``, among all those received so far or within ``timeout`` s."""
    chunks = Reassembler()
    done = 0
    deadline = time.monotonic() + timeout
    while True:
        for m in gcs.seen[done:]:
            if m.get_type() == "STATUSTEXT":
                text = chunks.feed((m.get_srcSystem(), m.get_srcComponent()), m.text,
                                   m.id, m.chunk_seq)
                if text is not None and words in text:
                    return text
        done = len(gcs.seen)
        if time.monotonic() >= deadline:
            return None
        gcs.poll(0.05)


def _quiet(gcs: Gcs, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        gcs.poll(0.05)


@pytest.mark.sitl
@pytest.mark.wallclock
def test_unsigned_commands_change_nothing_and_the_same_signed_are_accepted(tmp_path,
                                                                           key_file):
    port = free_udp_port()
    items = load_items(MISSION, "remus100-paper")
    with processes(*_specs(port, key_file), tmp_path=tmp_path):
        signed = Gcs(port, key=_key(key_file))
        unsigned = Gcs(port)
        try:
            _ready(signed)
            up = upload_blocking(signed.link, items, timeout_s=30)
            assert up.ok, up.message
            radius = signed.param_get(PARAM).param_value
            assert _vehicle_state(signed) == (False, Mode.STANDBY)
            # The unsigned ground station hears the (signed) vehicle, but is not heard.
            assert unsigned.wait_vehicle(10) is not None
            assert unsigned.command(ARM, 1.0, timeout=2.0, retries=2) == -1
            assert unsigned.command(SET_MODE, CUSTOM, float(Mode.LOITER), timeout=2.0,
                                    retries=2) == -1
            assert unsigned.param_set(PARAM, radius + 17.0, timeout=2.0, retries=2) is None
            cleared = clear_blocking(unsigned.link, timeout_s=4.0)
            assert not cleared.ok
            # ... and nothing changed:
            assert _vehicle_state(signed) == (False, Mode.STANDBY)
            assert signed.param_get(PARAM).param_value == radius
            down = download_blocking(signed.link, timeout_s=30)
            assert down.ok and len(down.items) == len(items)
            report = _texts(signed, "signing: rejected", 12.0)
            assert report is not None and "unsigned" in report and "255/190" in report
            # The same, signed, are accepted.
            assert signed.command(ARM, 1.0) == mav.MAV_RESULT_ACCEPTED
            assert signed.command(SET_MODE, CUSTOM, float(Mode.LOITER)) == \
                mav.MAV_RESULT_ACCEPTED
            assert _vehicle_state(signed) == (True, Mode.LOITER)
            assert signed.param_set(PARAM, radius + 17.0).param_value == radius + 17.0
            assert clear_blocking(signed.link, timeout_s=15.0).ok
            down = download_blocking(signed.link, timeout_s=30)
            assert down.ok and len(down.items) == 0
        finally:
            signed.close()
            unsigned.close()


@pytest.mark.sitl
@pytest.mark.wallclock
def test_replayed_wrongly_signed_and_keyless_setup_signing_packets_are_ignored(tmp_path, key_file):
    port = free_udp_port()
    with processes(*_specs(port, key_file), tmp_path=tmp_path):
        gcs = Gcs(port, key=_key(key_file))
        sent: list[bytes] = []
        send_raw = gcs.link.send_raw
        gcs.link.send_raw = lambda data: (sent.append(data), send_raw(data))
        attacker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        wrong = Gcs(port, key=new_key())
        unsigned = Gcs(port)
        try:
            _ready(gcs)
            sent.clear()
            assert gcs.command(ARM, 1.0) == mav.MAV_RESULT_ACCEPTED
            arm_packet = next(d for d in sent if d[7] == mav.MAVLINK_MSG_ID_COMMAND_LONG)
            assert arm_packet[2] & mav.MAVLINK_IFLAG_SIGNED
            assert gcs.command(ARM, 0.0) == mav.MAV_RESULT_ACCEPTED
            assert _vehicle_state(gcs)[0] is False
            for _ in range(3):                        # the captured arm, again and again
                attacker.sendto(arm_packet, ("127.0.0.1", port))
                time.sleep(0.2)
            _quiet(gcs, 1.0)
            assert _vehicle_state(gcs)[0] is False
            report = _texts(gcs, "replayed", 15.0)
            assert report is not None and "255/190" in report
            # Another key: not heard, not obeyed.
            assert wrong.command(ARM, 1.0, timeout=2.0, retries=2) == -1
            assert wrong.wait_vehicle(1.0) is None    # it cannot verify the vehicle either
            assert _vehicle_state(gcs)[0] is False
            report = _texts(gcs, "badly signed", 15.0)
            assert report is not None
            # SETUP_SIGNING unsigned, or with another key, changes no key; signed with the
            # key it is refused for the all-zero key ("signing off").
            for sender in (unsigned, wrong):
                sender.send(sender.mav.setup_signing_encode(
                    ids.VEHICLE_SYSID, ids.VEHICLE_COMPID, [7] * 32, 0))
            gcs.send(gcs.mav.setup_signing_encode(ids.VEHICLE_SYSID, ids.VEHICLE_COMPID,
                                                  [0] * 32, 0))
            refused = _texts(gcs, "SETUP_SIGNING from 255/190 refused", 5.0)
            assert refused is not None and "all-zero" in refused
            assert gcs.command(ARM, 1.0) == mav.MAV_RESULT_ACCEPTED    # the old key works
            assert _texts(gcs, "signing: new key", 0.5) is None
        finally:
            attacker.close()
            gcs.close()
            wrong.close()
            unsigned.close()


@pytest.mark.sitl
@pytest.mark.wallclock
def test_setup_signing_with_the_current_key_moves_ground_stations_to_the_new_key(
        tmp_path, key_file):
    """A key holder sends SETUP_SIGNING with a new key and switches to it (as MAVProxy's
    `signing setup` does). Then the vehicle obeys only the new key; a ground station left
    on the start key is ignored; the sim link keeps the start key, so the vehicle still
    flies a mission: the sim's own state stream, which only the start key verifies, shows
    it moving."""
    port = free_udp_port()
    start, new = _key(key_file), new_key()
    with processes(*_specs(port, key_file, ["--speedup", "4"]), tmp_path=tmp_path):
        gcs = Gcs(port, key=start)
        stale = Gcs(port, key=start, skip_sim_stream=False)
        try:
            _ready(gcs)
            assert stale.wait_type("LOCAL_POSITION_NED", 10, src=ids.SIM_SYSID) is not None
            clock = SigningClock(time.time)
            gcs.send(gcs.mav.setup_signing_encode(ids.VEHICLE_SYSID, ids.VEHICLE_COMPID,
                                                  list(new), clock.now()))
            gcs.link.rekey(new)
            assert _texts(gcs, "signing: new key from 255/190", 5.0) is not None
            # The start key no longer commands the vehicle, nor hears it.
            assert stale.command(ARM, 1.0, timeout=2.0, retries=2) == -1
            assert _vehicle_state(gcs) == (False, Mode.STANDBY)
            assert stale.wait_vehicle(1.0) is None
            report = _texts(gcs, "signing: rejected", 12.0)
            assert report is not None and "badly signed" in report
            # The new key does; and the vehicle flies on the sim link's start key.
            up = upload_blocking(gcs.link, load_items(MISSION, "remus100-paper"), timeout_s=30)
            assert up.ok, up.message
            assert gcs.command(ARM, 1.0) == mav.MAV_RESULT_ACCEPTED
            assert gcs.command(mav.MAV_CMD_MISSION_START, 0, 0) == mav.MAV_RESULT_ACCEPTED
            top, _ = _north_speed(stale, 4.0)
            assert top > 0.3, top
        finally:
            gcs.close()
            stale.close()


def _north_speed(gcs: Gcs, seconds: float) -> tuple[float, float]:
    """(largest |velocity| seen, last north position) of the sim's own state stream."""
    top, x = 0.0, math.nan
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        for m in gcs.poll(0.05):
            if m.get_type() == "LOCAL_POSITION_NED" and m.get_srcSystem() == ids.SIM_SYSID:
                top = max(top, math.hypot(m.vx, m.vy))
                x = m.x
    return top, x


@pytest.mark.sitl
@pytest.mark.wallclock
def test_an_unsigned_actuator_command_does_not_move_the_vehicle(tmp_path, key_file):
    """No autopilot: a stranger streams full thrust to the sim, unsigned, then signed."""
    port = free_udp_port()
    sim, _ = _specs(port, key_file)
    key = _key(key_file)
    with processes(sim, tmp_path=tmp_path):
        watcher = Gcs(port, key=key, skip_sim_stream=False)   # reads the sim's true state
        attacker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        controls = hil.encode_controls(hil.TAU_U_FULL_SCALE_N, 0.0)
        signer = Signer(key, SigningClock(time.time), 7)

        def stream(signed: bool, seconds: float) -> tuple[float, float]:
            top, x = 0.0, math.nan
            end = time.monotonic() + seconds
            seq = 0
            while time.monotonic() < end:
                data = fastcodec.encode_hil(seq, ids.VEHICLE_SYSID, ids.VEHICLE_COMPID, 0,
                                            controls, 0, 0, signer if signed else None)
                attacker.sendto(data, ("127.0.0.1", port))
                seq += 1
                t, xx = _north_speed(watcher, 0.05)
                top, x = max(top, t), xx if not math.isnan(xx) else x
            return top, x
        try:
            assert watcher.wait_type("LOCAL_POSITION_NED", 10, src=ids.SIM_SYSID) is not None
            top, x = stream(signed=False, seconds=3.0)
            assert top == 0.0 and x == 0.0
            report = _texts(watcher, "sim: signing: rejected", 5.0)
            assert report is not None and "unsigned" in report and "1/1" in report
            top, x = stream(signed=True, seconds=3.0)       # the control: it does move
            assert top > 0.2 and x > 0.1
        finally:
            attacker.close()
            watcher.close()


PYMAVLINK_RECIPE = """
import os, sys, time
os.environ["MAVLINK20"] = "1"          # before importing mavutil: MAVLink 2 from the start
from pymavlink import mavutil

port, key_path = sys.argv[1], sys.argv[2]
key = bytes.fromhex(open(key_path).read().strip())
conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255,
                                  source_component=190, dialect="common")
conn.setup_signing(key, sign_outgoing=True)
m = mavutil.mavlink
deadline = time.monotonic() + 15
while time.monotonic() < deadline:
    conn.mav.heartbeat_send(m.MAV_TYPE_GCS, m.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    conn.mav.command_long_send(1, 1, m.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=1.0)
    if ack is not None:    # the first may be TEMPORARILY_REJECTED: no vehicle state yet
        print("ACK", ack.result, "signed" if ack.get_signed() else "unsigned", flush=True)
        if ack.result == m.MAV_RESULT_ACCEPTED:
            break
if len(sys.argv) > 3:                  # then a new key for ground stations, and disarm
    new_key = bytes.fromhex(open(sys.argv[3]).read().strip())
    conn.mav.setup_signing_send(1, 1, list(new_key), conn.mav.signing.timestamp)
    conn.setup_signing(new_key, sign_outgoing=True)
    conn.mav.command_long_send(1, 1, m.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 0, 0, 0, 0, 0, 0)
    ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=5.0)
    print("NEW KEY ACK", None if ack is None else ack.result, flush=True)
"""


@pytest.mark.sitl
@pytest.mark.wallclock
def test_pymavlink_setup_signing_commands_the_vehicle(tmp_path, key_file):
    """The pymavlink recipes of docs/signing.md, as their own process: sign and arm; then
    SETUP_SIGNING, switch to the new key and disarm."""
    port = free_udp_port()
    new_file = write_key(tmp_path / "new.key", new_key())
    with processes(*_specs(port, key_file), tmp_path=tmp_path):
        watcher = Gcs(port, key=_key(key_file))
        renewed = Gcs(port, key=_key(new_file))
        try:
            done = _run([sys.executable, "-c", PYMAVLINK_RECIPE, str(port), str(key_file)])
            assert f"ACK {mav.MAV_RESULT_ACCEPTED} signed" in done.stdout, \
                done.stdout + done.stderr
            assert _vehicle_state(watcher)[0] is True
            done = _run([sys.executable, "-c", PYMAVLINK_RECIPE, str(port), str(key_file),
                         str(new_file)])
            assert f"NEW KEY ACK {mav.MAV_RESULT_ACCEPTED}" in done.stdout, \
                done.stdout + done.stderr
            assert _vehicle_state(renewed)[0] is False
        finally:
            watcher.close()
            renewed.close()


MAVPROXY = shutil.which("mavproxy.py")


@pytest.mark.sitl
@pytest.mark.wallclock
@pytest.mark.mavproxy
@pytest.mark.skipif(MAVPROXY is None, reason="MAVProxy not installed")
def test_mavproxy_with_signing_key_uploads_a_mission_and_arms_and_signing_setup_rekeys(
        tmp_path):
    from tests.test_mavproxy import Console
    passphrase = "sea trial 12"                   # a space: the command must quote it
    key_file = write_key(tmp_path / "mavproxy.key", key_from_passphrase(passphrase))
    port = free_udp_port()
    with processes(*_specs(port, key_file, ["--speedup", "4"]), tmp_path=tmp_path):
        watcher = Gcs(port, key=_key(key_file))
        console = Console(port, tmp_path, modules="wp,mode,arm,cmdlong,link,signing")
        try:
            console.expect("online system 1")
            console.send("arm throttle")              # not yet signed: ignored
            _quiet(watcher, 3.0)
            assert _vehicle_state(watcher)[0] is False, "\n".join(console.transcript)
            console.send(mavproxy_command(passphrase))
            console.expect("Setup signing key")
            console.send(f"wp load {ROOT / 'missions' / 'square.waypoints'}")
            console.expect("MISSION_ACK: TYPE_MISSION: ACCEPTED")
            console.send("arm throttle")
            armed = watcher.wait_type("HEARTBEAT", 10, where=lambda m: m.base_mode & 128)
            assert armed is not None, "\n".join(console.transcript)
            down = download_blocking(watcher.link, timeout_s=30)
            assert down.ok and len(down.items) > 1
            # `signing setup` sends SETUP_SIGNING signed with the key in use, then takes
            # the new key: the vehicle follows, and obeys MAVProxy's disarm.
            renewed = Gcs(port, key=key_from_passphrase("second watch"))
            try:
                console.send('signing setup "second watch"')
                console.expect("Sent secret_key")
                assert _texts(renewed, "signing: new key", 10.0) is not None, \
                    "\n".join(console.transcript)
                console.send("disarm")
                disarmed = renewed.wait_type("HEARTBEAT", 10,
                                             where=lambda m: not m.base_mode & 128)
                assert disarmed is not None, "\n".join(console.transcript)
                assert watcher.wait_vehicle(1.0) is None     # the start key hears nothing
            finally:
                renewed.close()
        finally:
            console.stop()
            watcher.close()



def _run(args: list[str], timeout: float = 60.0, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run(args, capture_output=True, text=True, timeout=timeout, cwd=cwd,
                          env={**os.environ, "PYTHONUNBUFFERED": "1"})


# --- refusals, from the real processes ----------------------------------------------------

@pytest.mark.parametrize("argv", [
    ["sim.cli", "--udp", "0"],
    ["autopilot.vehicle.cli", "--connect", "127.0.0.1:9"],
    ["gcs_tools.cli", "status", "--udp", "127.0.0.1:9"],
    ["gcs_tools.cli", "log", "--udp", "127.0.0.1:9", "--out", "never.mcap"],
    ["gcs_tools.run", "--out", "never"],
], ids=["auv-sim", "auv-autopilot", "auv-gcs status", "auv-gcs log", "auv-run"])
@pytest.mark.slow
def test_a_key_file_others_can_read_is_refused(tmp_path, argv):
    path = write_key(tmp_path / "shared.key", new_key())
    path.chmod(0o644)
    done = _run([*module_cmd(argv[0], *argv[1:]), "--signing-key", str(path)], cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert "0644" in done.stderr and "chmod 600" in done.stderr
    assert not (tmp_path / "never.mcap").exists()


NO_BIND = """
import socket, sys
def refuse(*args, **kwargs):
    print("BOUND", args, file=sys.stderr)
    sys.exit(99)
socket.socket.bind = refuse
from sim.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize("address", ["0.0.0.0:14550", "192.0.2.10:14550"])
@pytest.mark.slow
def test_listen_beyond_loopback_without_a_key_is_refused_before_binding(address):
    done = _run([sys.executable, "-c", NO_BIND, "--listen", address])
    assert done.returncode == 2, done.stderr
    assert "BOUND" not in done.stderr
    assert "is not loopback" in done.stderr and "--signing-key" in done.stderr
