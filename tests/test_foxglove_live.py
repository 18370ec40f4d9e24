"""`auv-gcs live`: the Foxglove WebSocket protocol (foxglove.websocket.v1) server.

Unit: the router (channels, schemas, the per-channel rate limit, the lockstep fast skip)
on a synthetic session; the binary messageData frame layout of the spec. End to end: sim,
autopilot and `auv-gcs live` as processes, a WebSocket client that speaks the protocol as
Foxglove does (serverInfo, advertise, subscribe, messageData, unsubscribe). The
subprotocol handshake: `auv-gcs live` alone, a UDP socket standing in for the sim's hub,
and clients offering foxglove.sdk.v1 (the Foxglove SDK's name for the same protocol, which
Lichtblick >= 1.22.1 offers), foxglove.websocket.v1, both, or neither.
"""

from __future__ import annotations

import asyncio
import json
import re
import socket
import struct
import time

import jsonschema
import pytest
from mcap_doubles import synthetic_session

from gcs_tools.foxglove.live import (
    SUBPROTOCOL,
    LiveRouter,
    LiveServer,
    LiveSettings,
    _Client,
    message_data,
)
from tests.sitl import free_udp_port, processes

pytestmark = pytest.mark.sitl


def _route(rate_hz: float, wall_per_sim: float):
    """Feed a 5 s synthetic session (200 Hz sim state, 10 Hz telemetry) as if it arrived
    at ``1 / wall_per_sim`` times real time; (router, sent [(channel, t_ns, payload)])."""
    router = LiveRouter(LiveSettings(max_rate_hz=rate_hz))
    sent = []
    for m in synthetic_session(duration_s=5.0):
        sent += router.feed(m.data, m.sim_time_ns / 1e9 * wall_per_sim)
    return router, sent


def test_router_serves_the_logger_channels_with_their_schemas():
    router, sent = _route(rate_hz=1000.0, wall_per_sim=1.0)
    topics = {ch.topic: ch for ch in router.channels}
    for topic in ("/mavlink/250/191/LOCAL_POSITION_NED", "/mavlink/1/1/HIL_ACTUATOR_CONTROLS",
                  "/mavlink/1/1/NAMED_VALUE_FLOAT", "/tf", "/vehicle/pose",
                  "/vehicle/location", "/reference/path", "/mission/waypoints", "/log"):
        assert topic in topics, sorted(topics)
    assert topics["/vehicle/pose"].schema_name == "foxglove.PoseInFrame"
    assert [ch.id for ch in router.channels] == list(range(1, len(router.channels) + 1))
    # every payload is valid against its channel's advertised schema
    checked = set()
    for ch, _, payload in sent:
        if ch.topic not in checked:
            jsonschema.validate(json.loads(payload), json.loads(ch.schema))
            checked.add(ch.topic)
    assert checked == set(topics)
    # log times are sim time and never go back
    times = [t for _, t, _ in sent]
    assert times == sorted(times) and times[-1] == pytest.approx(5e9, abs=2e7)


def test_router_rate_limit_per_stream_never_drops_events():
    # the session arriving at 10x real time: 0.5 s of wall time for 5 s of sim
    router, sent = _route(rate_hz=20.0, wall_per_sim=0.1)
    limit = 0.5 * 20 + 1            # one per 1/20 s of wall time, +1 for the first
    per_key: dict[object, int] = {}
    for ch, _, payload in sent:
        key = ch.topic
        if ch.topic.endswith("/NAMED_VALUE_FLOAT"):
            key = (ch.topic, json.loads(payload)["name"])
        elif ch.topic == "/tf":
            key = (ch.topic, json.loads(payload)["child_frame_id"])
        per_key[key] = per_key.get(key, 0) + 1
    streams = ["/mavlink/250/191/LOCAL_POSITION_NED", "/mavlink/1/1/ATTITUDE",
               "/mavlink/1/1/POSITION_TARGET_LOCAL_NED", "/vehicle/pose", ("/tf", "base_link")]
    streams += [("/mavlink/1/1/NAMED_VALUE_FLOAT", n) for n in ("s1", "s2", "tau_u", "tau_r")]
    for key in streams:                               # periodic: at the limit, per name
        assert per_key[key] == limit, (key, per_key)
    assert per_key[("/tf", "ned")] >= 5               # the static transform is its own key
    # events are never dropped: every one fed is sent
    fed: dict[str, int] = {}
    for m in synthetic_session(duration_s=5.0):
        fed[m.name] = fed.get(m.name, 0) + 1
    for name in ("STATUSTEXT", "HEARTBEAT", "MISSION_ITEM_INT", "MISSION_ACK",
                 "MISSION_COUNT"):
        got = sum(n for k, n in per_key.items() if isinstance(k, str)
                  and k.endswith("/" + name))
        assert got == fed[name], (name, got, fed[name])
    assert per_key["/log"] == fed["STATUSTEXT"] and per_key["/mission/waypoints"] >= 1
    # the sim's 200 Hz state whose channel was not due was dropped without decoding
    assert router.skipped >= 1000 - limit - 5


def test_a_new_subscription_gets_the_newest_message_at_once():
    """Mission waypoints are derived only when the mission is on the wire (upload): a
    view opened later still gets them when it subscribes; later messages follow."""
    router, sent = _route(rate_hz=1000.0, wall_per_sim=1.0)
    server = LiveServer()
    for ch in router.channels:
        server.advertise(ch)
    for ch, t_ns, payload in sent:
        server.publish(ch, t_ns, payload)
    wp = next(ch for ch in router.channels if ch.topic == "/mission/waypoints")
    newest = [(t, p) for ch, t, p in sent if ch is wp][-1]
    client = _Client(ws=None)
    server.clients.add(client)
    server._on_client_text(client, json.dumps(
        {"op": "subscribe", "subscriptions": [{"id": 5, "channelId": wp.id},
                                              {"id": 6, "channelId": 9999}]}))
    assert client.subs == {5: wp.id}                       # unknown channel ignored
    assert client.queue.get_nowait() == message_data(5, *newest)
    assert len(json.loads(newest[1])["poses"]) == 4         # the four waypoints
    server.publish(wp, newest[0] + 1, b"{}")
    assert client.queue.get_nowait() == message_data(5, newest[0] + 1, b"{}")
    server._on_client_text(client, json.dumps({"op": "unsubscribe", "subscriptionIds": [5]}))
    server.publish(wp, newest[0] + 2, b"{}")
    assert client.queue.empty()


@pytest.mark.parametrize("fields, words", [
    (dict(ws_host="0.0.0.0"), "loopback"),
    (dict(ws_port=70000), "ws_port"),
    (dict(max_rate_hz=0.0), "max_rate_hz"),
    (dict(remote=("10.1.2.3", 14550)), "loopback"),
])
def test_live_settings_refuse_bad_values(fields, words):
    with pytest.raises(ValueError, match=words):
        LiveSettings(**fields)


async def _session(ws_port: int) -> dict:
    import websockets

    async with websockets.connect(f"ws://127.0.0.1:{ws_port}",
                                  subprotocols=[SUBPROTOCOL]) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        first = json.loads(await asyncio.wait_for(ws.recv(), 5))
        assert first["op"] == "serverInfo" and first["name"]
        channels: dict[int, dict] = {}
        deadline = time.monotonic() + 10
        while not any(c["topic"] == "/vehicle/pose" for c in channels.values()):
            assert time.monotonic() < deadline, channels
            msg = await asyncio.wait_for(ws.recv(), 5)
            if isinstance(msg, str):
                adv = json.loads(msg)
                assert adv["op"] == "advertise"
                channels.update({c["id"]: c for c in adv["channels"]})
        pose = next(c for c in channels.values() if c["topic"] == "/vehicle/pose")
        await ws.send(json.dumps({"op": "subscribe",
                                  "subscriptions": [{"id": 42, "channelId": pose["id"]}]}))
        frames = []
        while len(frames) < 10:
            msg = await asyncio.wait_for(ws.recv(), 5)
            if isinstance(msg, bytes):
                frames.append(msg)
        await ws.send(json.dumps({"op": "unsubscribe", "subscriptionIds": [42]}))
        after = []
        end = time.monotonic() + 1.5
        while time.monotonic() < end:
            try:
                msg = await asyncio.wait_for(ws.recv(), 0.2)
            except TimeoutError:
                continue
            if isinstance(msg, bytes):
                after.append(msg)
        return {"pose": pose, "frames": frames, "after": after}


def test_live_server_speaks_the_foxglove_websocket_protocol(tmp_path):
    port = free_udp_port()
    specs = [("sim.cli", ["--udp", str(port), "--speedup", "4", "--quiet"]),
             ("autopilot.vehicle.cli", ["--connect", f"127.0.0.1:{port}", "--reference", "line",
                                "--autostart", "--quiet"]),
             ("gcs_tools.cli", ["live", "--udp", f"127.0.0.1:{port}", "--ws-port", "0",
                                    "--max-rate-hz", "20"])]
    with processes(*specs, tmp_path=tmp_path) as procs:
        deadline = time.monotonic() + 10
        while (found := re.search(r"ws://127\.0\.0\.1:(\d+)", procs[2].output())) is None:
            assert time.monotonic() < deadline and procs[2].alive(), procs[2].output()
            time.sleep(0.1)
        got = asyncio.run(_session(int(found.group(1))))
        assert procs[2].alive(), procs[2].output()
    pose = got["pose"]
    assert (pose["encoding"], pose["schemaName"], pose["schemaEncoding"]) == \
        ("json", "foxglove.PoseInFrame", "jsonschema")
    schema = json.loads(pose["schema"])
    stamps, norths = [], []
    for f in got["frames"]:
        op, sub, t_ns = struct.unpack_from("<BIQ", f)
        assert (op, sub) == (0x01, 42)
        body = json.loads(f[13:])
        jsonschema.validate(body, schema)
        assert body["frame_id"] == "ned"
        assert body["timestamp"]["sec"] * 10**9 + body["timestamp"]["nsec"] == t_ns
        stamps.append(t_ns)
        norths.append(body["pose"]["position"]["x"])
    # (the rate limit is checked in the router's unit test: here the sim's speed, and so
    # the poses' spacing, depends on the machine's load)
    assert stamps == sorted(stamps) and stamps[-1] > stamps[0]
    assert norths[-1] > norths[0]                   # the line reference moves it north
    # after unsubscribe nothing more for subscription 42 (at most what was in flight)
    assert len([f for f in got["after"] if struct.unpack_from("<I", f, 1)[0] == 42]) <= 3


# --- the subprotocol handshake --------------------------------------------------------------

SDK_V1 = "foxglove.sdk.v1"
WS_V1 = "foxglove.websocket.v1"


@pytest.fixture(scope="module")
def live_alone(tmp_path_factory):
    """`auv-gcs live` joined to a bare UDP socket (the hub's place): (ws port, hub socket,
    live's UDP address)."""
    hub = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    hub.bind(("127.0.0.1", 0))
    hub.settimeout(10)
    port = hub.getsockname()[1]
    spec = ("gcs_tools.cli", ["live", "--udp", f"127.0.0.1:{port}", "--ws-port", "0",
                              "--quiet"])
    try:
        with processes(spec, tmp_path=tmp_path_factory.mktemp("live")) as (live,):
            deadline = time.monotonic() + 10
            while (found := re.search(r"ws://127\.0\.0\.1:(\d+)", live.output())) is None:
                assert time.monotonic() < deadline and live.alive(), live.output()
                time.sleep(0.1)
            _, live_addr = hub.recvfrom(4096)          # its join heartbeat
            yield int(found.group(1)), hub, live_addr
            assert live.alive(), live.output()
    finally:
        hub.close()


async def _handshake(ws_port: int, offered: list[str]) -> tuple[str | None, dict]:
    import websockets

    async with websockets.connect(f"ws://127.0.0.1:{ws_port}", subprotocols=offered) as ws:
        return ws.subprotocol, json.loads(await asyncio.wait_for(ws.recv(), 5))


@pytest.mark.parametrize("offered, chosen", [
    ([SDK_V1], SDK_V1),
    ([SDK_V1, WS_V1], WS_V1),
    ([WS_V1, SDK_V1], WS_V1),
    ([WS_V1], WS_V1),
])
def test_live_accepts_the_sdk_name_of_the_protocol(live_alone, offered, chosen):
    ws_port, _hub, _addr = live_alone
    subprotocol, first = asyncio.run(_handshake(ws_port, offered))
    assert subprotocol == chosen
    assert first["op"] == "serverInfo" and first["name"] == "auv-gcs live"
    assert first["capabilities"] == [] and isinstance(first["sessionId"], str)


def test_live_refuses_a_client_offering_neither_name(live_alone):
    import websockets

    ws_port, _hub, _addr = live_alone
    with pytest.raises(websockets.exceptions.InvalidStatus) as info:
        asyncio.run(_handshake(ws_port, ["foxglove.websocket.v2"]))
    assert info.value.response.status_code == 400
    with pytest.raises(websockets.exceptions.InvalidStatus):
        asyncio.run(_handshake(ws_port, []))


async def _sdk_session(ws_port: int, send_heartbeat) -> tuple[dict, list[bytes]]:
    """Over foxglove.sdk.v1 only: serverInfo, the advertised HEARTBEAT channel, subscribe,
    the latched message and the next one."""
    import websockets

    async with websockets.connect(f"ws://127.0.0.1:{ws_port}", subprotocols=[SDK_V1]) as ws:
        assert json.loads(await asyncio.wait_for(ws.recv(), 5))["op"] == "serverInfo"
        send_heartbeat(3)
        channel = None
        while channel is None:
            msg = json.loads(await asyncio.wait_for(ws.recv(), 5))
            assert msg["op"] == "advertise"
            channel = next((c for c in msg["channels"]
                            if c["topic"] == "/mavlink/1/1/HEARTBEAT"), None)
        await ws.send(json.dumps({"op": "subscribe",
                                  "subscriptions": [{"id": 7, "channelId": channel["id"]}]}))
        frames = [await asyncio.wait_for(ws.recv(), 5)]        # the newest, at once
        send_heartbeat(4)
        while len(frames) < 2:
            msg = await asyncio.wait_for(ws.recv(), 5)
            if isinstance(msg, bytes):
                frames.append(msg)
        return channel, frames


def test_sdk_subprotocol_client_subscribes_and_gets_message_data(live_alone):
    from pymavlink.dialects.v20 import common as mav

    ws_port, hub, live_addr = live_alone
    vehicle = mav.MAVLink(None, srcSystem=1, srcComponent=1)

    def send_heartbeat(custom_mode: int) -> None:
        hub.sendto(vehicle.heartbeat_encode(mav.MAV_TYPE_SUBMARINE, mav.MAV_AUTOPILOT_GENERIC,
                                            0, custom_mode, mav.MAV_STATE_STANDBY
                                            ).pack(vehicle), live_addr)

    channel, frames = asyncio.run(_sdk_session(ws_port, send_heartbeat))
    assert (channel["encoding"], channel["schemaEncoding"]) == ("json", "jsonschema")
    modes = []
    for f in frames:
        op, sub, _t_ns = struct.unpack_from("<BIQ", f)
        assert (op, sub) == (0x01, 7)
        body = json.loads(f[13:])
        jsonschema.validate(body, json.loads(channel["schema"]))
        modes.append(body["custom_mode"])
    assert modes == [3, 4]
