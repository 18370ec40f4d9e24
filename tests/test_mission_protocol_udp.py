"""Mission microservice end to end over real loopback UDP through a lossy relay.

The vehicle (`MissionServer` on a `MavUdp` endpoint, system 1 component 1) runs in its own
thread; the ground station (`MissionClient`, 255/190) runs in the test's thread; both join
a `LossyRelay` on 127.0.0.1 that, like auv-sim's port, relays every datagram to the other
peers, dropping 20 % and duplicating 5 % in each direction. Threads and sockets are stopped
and closed by the fixture whatever the test's outcome.

The vehicle uses the spec's budget (250 ms, 5 retries); the ground station 12 retries,
since at 20 % loss the spec's 5 give up on about 1 download in 20 (measured in
test_mission_protocol_lossy.py), which is not what these tests are about.
"""

import queue
import socket
import threading
import time

import pytest
from lossy_relay import LossyRelay
from pymavlink.dialects.v20 import common as mav
from test_mission_protocol import OLD, same_items, wp

from autopilot.link.ids import GCS_COMPID, GCS_SYSID, VEHICLE_COMPID, VEHICLE_SYSID
from autopilot.link.udp import MavUdp
from autopilot.mission.server import MissionServer, ServerState
from gcs_tools.mission.client import (
    MissionClient,
    MissionClientSettings,
    clear_blocking,
    download_blocking,
    set_current_blocking,
    upload_blocking,
)

CLIENT = MissionClientSettings(max_retries=12)


class VehicleThread:
    """The vehicle's loop: heartbeat at 2 Hz, handle every message, tick the server."""

    def __init__(self, relay_address):
        self.link = MavUdp(relay_address, VEHICLE_SYSID, VEHICLE_COMPID)
        self.outcomes: queue.Queue = queue.Queue()
        self.missions: queue.Queue = queue.Queue()
        self.server = MissionServer(self.link.send, lambda items: ("ok", len(items)),
                                    lambda items, obj: self.missions.put(items),
                                    on_outcome=self.outcomes.put)
        self.server.install(OLD)
        self._stop = threading.Event()
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="vehicle", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def _run(self) -> None:
        try:
            next_heartbeat = 0.0
            while not self._stop.is_set():
                now = time.monotonic()
                if now >= next_heartbeat:
                    self.link.send(mav.MAVLink_heartbeat_message(
                        mav.MAV_TYPE_SUBMARINE, mav.MAV_AUTOPILOT_GENERIC, 0, 0,
                        mav.MAV_STATE_STANDBY, 3))
                    next_heartbeat = now + 0.5
                for msg in self.link.recv(timeout=0.005):
                    self.server.handle(msg, time.monotonic())
                self.server.tick(time.monotonic())
        except BaseException as exc:   # re-raised in the test's thread by stop()
            self.error = exc

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)
        self.link.close()
        assert not self._thread.is_alive(), "vehicle thread did not stop"
        if self.error is not None:
            raise self.error


@pytest.fixture
def network():
    relay = LossyRelay(drop=0.20, duplicate=0.05, seed=2024).start()
    vehicle = None
    try:
        vehicle = VehicleThread(relay.address)
        vehicle.start()
        assert relay.wait_for_peers(1), "the vehicle never reached the relay"
        yield relay, vehicle
    finally:
        try:
            if vehicle is not None:
                vehicle.stop()
        finally:
            relay.stop()
    assert relay.error is None, relay.error


@pytest.mark.slow
def test_upload_and_download_over_lossy_udp(network):
    relay, vehicle = network
    new = [wp(i) for i in range(15)]
    seen = []
    with MavUdp(relay.address, GCS_SYSID, GCS_COMPID) as link:
        up = upload_blocking(link, new, timeout_s=60, settings=CLIENT,
                             progress=lambda seq, total: seen.append((seq, total)))
        assert up.ok, up.message
        assert seen == [(i, 15) for i in range(15)]
        assert same_items(vehicle.missions.get(timeout=5), new)
        down = download_blocking(link, timeout_s=60, settings=CLIENT)
        assert down.ok, down.message
        assert same_items(down.items, new)
        assert same_items(vehicle.server.items, new)
        current = set_current_blocking(link, 7, timeout_s=30, settings=CLIENT)
        assert current.ok, current.message
        assert vehicle.server.current_seq == 7
        cleared = clear_blocking(link, timeout_s=30, settings=CLIENT)
        assert cleared.ok, cleared.message
        assert vehicle.server.items == () and vehicle.missions.get(timeout=5) == ()
    assert relay.dropped > 0 and relay.duplicated > 0   # the loss really happened
    print(f"\nUDP 15 items: upload {up.elapsed_s:.2f} s ({up.resends} re-sends), download "
          f"{down.elapsed_s:.2f} s ({down.resends} re-sends); relay dropped "
          f"{relay.dropped}/{relay.dropped + relay.forwarded - relay.duplicated}, "
          f"duplicated {relay.duplicated}")


@pytest.mark.slow
def test_cut_off_upload_over_lossy_udp_leaves_the_old_mission(network):
    relay, vehicle = network
    new = [wp(i) for i in range(10)]
    with MavUdp(relay.address, GCS_SYSID, GCS_COMPID) as link:
        client = MissionClient(link.send, settings=CLIENT)
        confirmed = []
        client.upload(new, time.monotonic(), progress=lambda s, n: confirmed.append(s))
        deadline = time.monotonic() + 30
        while len(confirmed) < 5 and client.busy and time.monotonic() < deadline:
            for msg in link.recv(timeout=0.01):
                client.handle(msg, time.monotonic())
            client.tick(time.monotonic())
        assert len(confirmed) >= 5, client.result
        cut = time.monotonic()
    # The GCS has gone silent (socket closed) half way through.
    outcome = vehicle.outcomes.get(timeout=10)
    abandoned_after = time.monotonic() - cut
    print(f"\nabandoned {abandoned_after:.2f} s after the cut: {outcome.describe()}")
    assert outcome.result == mav.MAV_MISSION_OPERATION_CANCELLED, outcome
    assert 5 <= outcome.seq < 10
    assert abandoned_after < 3.0       # 6 x 250 ms after its last request, plus slack
    assert vehicle.server.state is ServerState.IDLE
    assert vehicle.missions.empty()
    with MavUdp(relay.address, GCS_SYSID, GCS_COMPID) as link:
        down = download_blocking(link, timeout_s=60, settings=CLIENT)
    assert down.ok, down.message
    assert same_items(down.items, OLD)


def test_blocking_helper_gives_up_at_its_deadline_when_nobody_answers():
    """No vehicle behind the port: the deadline, not the retries, ends the upload."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as silent:
        silent.bind(("127.0.0.1", 0))            # a port that receives but never answers
        with MavUdp(silent.getsockname(), GCS_SYSID, GCS_COMPID) as link:
            t0 = time.monotonic()
            r = upload_blocking(link, [wp(0)], timeout_s=0.5)
            took = time.monotonic() - t0
    assert not r.ok and r.result is None
    assert r.message.endswith("deadline of 0.5 s passed")
    assert 0.5 <= took < 1.0
