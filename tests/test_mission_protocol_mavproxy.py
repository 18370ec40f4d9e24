"""MAVProxy compatibility of the vehicle's MissionServer.

What MAVProxy 1.8's ``MAVProxy/modules/lib/mission_item_protocol.py`` does, read from its
source, and what the server must therefore put up with:

- upload (``send_all_items``): one MISSION_COUNT, never re-sent; every MISSION_REQUEST and
  MISSION_REQUEST_INT addressed to exactly its (source_system, source_component) is
  answered with MISSION_ITEM_INT (``wp_use_mission_int`` defaults to True); once it has
  sent the last item, or 10 s after its last activity, it answers no more; a MISSION_ACK
  is not waited for;
- download (``fetch``): MISSION_REQUEST_LIST; on MISSION_COUNT it requests up to 5 items
  at once with MISSION_REQUEST_INT, any order of arrival is fine, missing ones are
  re-requested on its 0.5 s idle timer when not requested in the last 2 s; it sends **no**
  final MISSION_ACK; a lost MISSION_REQUEST_LIST or MISSION_COUNT is not retried (the
  user types ``wp list`` again, which the tests below do after 3 s);
- x/y conversion between its float MISSION_ITEM store and MISSION_ITEM_INT is by command
  (``has_location``) and truncates: ``int(x * 1e7)``.

The first tests replay that behaviour with a small emulator driven in simulated time; the
last drives MAVProxy's real ``WPModule`` (skipped if MAVProxy is not installed) with a stub
mpstate and a fake clock patched into its modules.
"""

import math
import random
import types

import pytest
from lossy_relay import SimNet
from pymavlink.dialects.v20 import common as mav
from test_mission_protocol import OLD, same_items, wp

from autopilot.mission.protocol import MissionItem
from autopilot.mission.server import MissionServer
from gcs_tools.mission.client import MissionClient

MAVPROXY = (255, 190)


class Vehicle:
    def __init__(self, net):
        self.ep = net.endpoint("vehicle", 1, 1)
        self.missions: list = []
        self.server = MissionServer(self.ep.send, lambda items: len(items),
                                    lambda items, obj: self.missions.append(items))
        self.server.install(OLD)
        self.ep.party = self.server


class MAVProxyLike:
    """The upload and download behaviour listed in the module docstring."""

    def __init__(self, net, ids=MAVPROXY):
        self.ep = net.endpoint("mavproxy", *ids)
        self.ep.party = self
        self.ids = ids
        self.now = 0.0
        self.loading = False
        self.last_activity = 0.0
        self.to_send: list = []
        self.expected = 0
        self.received: dict = {}
        self.requested: dict = {}
        self.fetching = False
        self.next_idle = 0.0
        self.last_item_time = -math.inf

    # upload
    def send_all(self, items):
        self.to_send = list(items)
        self.loading = True
        self.last_activity = self.now
        self.ep.send(mav.MAVLink_mission_count_message(1, 1, len(items), 0))

    # download
    def fetch(self):
        self.fetching = True
        self.fetch_time = self.now
        self.received = {}
        self.requested = {}
        self.ep.send(mav.MAVLink_mission_request_list_message(1, 1, 0))

    def _request_missing(self):
        have = 0
        while have in self.received:
            have += 1
        for seq in range(have, min(have + 5, self.expected)):
            if seq in self.received or self.now - self.requested.get(seq, -9) < 2:
                continue
            self.requested[seq] = self.now
            self.ep.send(mav.MAVLink_mission_request_int_message(1, 1, seq, 0))

    def handle(self, m, now):
        self.now = now
        t = m.get_type()
        if t in ("MISSION_REQUEST", "MISSION_REQUEST_INT"):
            if (m.target_system, m.target_component) != self.ids:
                return
            if not self.loading or now > self.last_activity + 10:
                self.loading = False
                return
            if m.seq >= len(self.to_send):
                return
            self.ep.send(self.to_send[m.seq].to_int_msg(1, 1, seq=m.seq))
            self.last_activity = now
            if m.seq == len(self.to_send) - 1:
                self.loading = False
        elif t == "MISSION_COUNT" and self.fetching:
            self.received = {}
            self.expected = m.count
            self._request_missing()
        elif t == "MISSION_ITEM_INT" and self.fetching:
            self.last_item_time = now
            self.received.setdefault(m.seq, MissionItem.from_int_msg(m))
            if len(self.received) == self.expected:
                self.fetching = False          # done; no MISSION_ACK, like MAVProxy
            else:
                self._request_missing()

    def tick(self, now):
        self.now = now
        if now >= self.next_idle:
            self.next_idle = now + 0.5
            if self.fetching and self.expected and now - self.last_item_time >= 2:
                self._request_missing()
            if self.fetching and not self.expected and now - self.fetch_time > 3:
                self.fetch()                   # the user types "wp list" again

    def next_deadline(self):
        return self.next_idle

    @property
    def items(self):
        return [self.received[i] for i in range(self.expected)]


def test_mavproxy_like_upload_with_duplicates_and_reordering():
    net = SimNet(random.Random(3), drop=0.0, duplicate=0.05)
    v = Vehicle(net)
    mp = MAVProxyLike(net)
    new = [wp(i) for i in range(25)]
    mp.send_all(new)
    assert net.drive(lambda: bool(v.missions), 60)
    assert same_items(v.server.items, new)


def test_mavproxy_like_download_is_pipelined_unacknowledged_and_blocks_nobody():
    net = SimNet(random.Random(4), drop=0.2, duplicate=0.05)
    Vehicle(net)
    mp = MAVProxyLike(net)
    mp.fetch()
    assert net.drive(lambda: not mp.fetching, 120)
    assert same_items(mp.items, OLD)
    # MAVProxy never sent a final ACK: another ground station can upload at once.
    gcs = net.endpoint("gcs", 254, 190)
    client = MissionClient(gcs.send, sysid=254, compid=190)
    gcs.party = client
    client.upload([wp(0), wp(1), wp(2)], net.now)
    assert net.drive(lambda: not client.busy, net.now + 120)
    assert client.result.ok, client.result.message


def test_mavproxy_like_upload_whose_last_item_is_lost_fails_cleanly():
    """MAVProxy stops answering after sending its last item; if that item is lost the
    vehicle's re-requests go unanswered: it must abandon and keep the old mission."""
    net = SimNet(random.Random(5), drop=0.0, duplicate=0.0)
    v = Vehicle(net)
    mp = MAVProxyLike(net)
    mp.send_all([wp(0), wp(1)])
    original = net.transmit

    def lose_item_1(src, data):
        decoded = mav.MAVLink(None).parse_buffer(data)[0]
        if src is mp.ep and decoded.get_type() == "MISSION_ITEM_INT" and decoded.seq == 1:
            return
        original(src, data)
    net.transmit = lose_item_1
    assert net.drive(lambda: v.server.upload_partner is None and net.now > 0.1, 10)
    assert v.server.items == OLD and v.missions == []


# --------------------------------------------------------------------------- real MAVProxy
class FakeClock:
    """Stands in for the ``time`` module inside MAVProxy's modules."""

    def __init__(self):
        self.t = 1_000_000.0

    def time(self):
        return self.t

    def asctime(self, *a):
        return "fake"

    def localtime(self, *a):
        return None


class Writer:
    def __init__(self, net, ep):
        self.net, self.ep = net, ep

    def write(self, data):
        self.net.transmit(self.ep, bytes(data))


class FakeMaster:
    def __init__(self, net, ep, clock):
        self.mav = mav.MAVLink(Writer(net, ep), srcSystem=MAVPROXY[0], srcComponent=MAVPROXY[1])
        self.messages: dict = {}
        self.clock = clock
        self.start_time = clock.t

    def time_since(self, mtype):
        if mtype not in self.messages:
            return self.clock.t - self.start_time
        return self.clock.t - self.messages[mtype]


class Console:
    def __init__(self):
        self.lines = []

    def writeln(self, text, **kw):
        self.lines.append(text)

    error = writeln

    def set_status(self, *a, **kw):
        pass


class RealMAVProxy:
    """MAVProxy's WPModule as a SimNet party (its idle loop polled every 0.1 s)."""

    def __init__(self, net, monkeypatch):
        wpmod = pytest.importorskip("MAVProxy.modules.mavproxy_wp")
        from MAVProxy.modules.lib import mission_item_protocol
        from pymavlink import mavutil, mavwp
        from pymavlink.dialects.v20 import ardupilotmega
        # mavproxy.py sets MAVLINK20=1 before loading the dialect; do the same here.
        monkeypatch.setattr(mavutil, "mavlink", ardupilotmega)
        self.clock = FakeClock()
        for module in (wpmod, mission_item_protocol, mavutil, mavwp):
            monkeypatch.setattr(module, "time", self.clock)
        self.ep = net.endpoint("mavproxy", *MAVPROXY)
        self.ep.party = self
        self.master = FakeMaster(net, self.ep, self.clock)
        self.console = Console()
        settings = types.SimpleNamespace(
            source_system=MAVPROXY[0], source_component=MAVPROXY[1], target_system=1,
            target_component=1, wp_use_mission_int=True, wpupdates=False,
            wp_use_waypoint_set_current=False)
        self.mpstate = types.SimpleNamespace(
            public_modules={}, command_map={}, completions={}, multi_instance={},
            instance_count={}, settings=settings, console=self.console,
            continue_mode=False, status=types.SimpleNamespace(logdir=None),
            master=lambda: self.master, module=lambda name: None,
            functions=types.SimpleNamespace(say=lambda *a, **k: None))
        self.wp = wpmod.WPModule(self.mpstate)

    def handle(self, m, now):
        self.clock.t = 1_000_000.0 + now
        m._timestamp = self.clock.t          # what mavutil's connection stamps
        self.master.messages[m.get_type()] = self.clock.t
        self.wp.mavlink_packet(m)

    def tick(self, now):
        self.clock.t = 1_000_000.0 + now
        self.wp.idle_task()

    def next_deadline(self):
        return self.clock.t - 1_000_000.0 + 0.1


@pytest.mark.mavproxy
def test_real_mavproxy_wp_module_uploads_to_and_downloads_from_the_server(monkeypatch):
    net = SimNet(random.Random(6), drop=0.0, duplicate=0.05)
    v = Vehicle(net)
    mp = RealMAVProxy(net, monkeypatch)
    # Upload: MAVProxy keeps float MISSION_ITEMs (degrees) and converts when sending.
    loader = mp.wp.wploader
    loader.clear()
    floats = [mav.MAVLink_mission_item_message(
        1, 1, i, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_CMD_NAV_WAYPOINT, 0, 1,
        0.0, 2.0, 0.0, math.nan, 41.5 + 1e-4 * i, -70.6 - 1e-4 * i, -3.0 - i, 0)
        for i in range(8)]
    for f in floats:
        loader.add(f)
    loader.expected_count = len(floats)
    mp.wp.send_all_waypoints()
    assert net.drive(lambda: bool(v.missions), 30)
    want = [MissionItem.from_int_msg(mp.wp.wp_to_mission_item_int(loader.wp(i)))
            for i in range(len(floats))]
    assert same_items(v.server.items, want)
    assert any("Sent all 8 waypoints" in line for line in mp.console.lines)
    # Download with 20 % loss: MAVProxy's own re-request timer recovers.
    net.drop = 0.2
    mp.wp.wp_op = "fetch"
    for _attempt in range(10):             # the user re-types "wp list" if nothing comes
        mp.wp.request_list_send()
        if net.drive(lambda: mp.wp.wp_op is None or mp.wp.wploader.count() > 0,
                     net.now + 3):
            break
    assert net.drive(lambda: mp.wp.wp_op is None, net.now + 120)
    got = [mp.wp.wploader.wp(i) for i in range(mp.wp.wploader.count())]
    assert len(got) == 8
    for g, w in zip(got, want, strict=True):
        # MAVProxy stores degrees (x * 1e-7); its float64 round trip is good to 1e-12 deg.
        assert g.x == pytest.approx(w.x * 1e-7, abs=1e-12)
        assert g.y == pytest.approx(w.y * 1e-7, abs=1e-12)
        assert (g.z, g.command, g.frame) == (w.z, w.command, w.frame)
        assert math.isnan(g.param4)
