"""`auv-gcs live`: the MAVLink network, live, in Foxglove or Lichtblick.

A WebSocket server on 127.0.0.1 speaking the Foxglove WebSocket protocol
(``foxglove.websocket.v1``, https://github.com/foxglove/ws-protocol, docs/spec.md) that
Foxglove and the open-source Lichtblick connect to ("Open connection", "Foxglove
WebSocket", ``ws://127.0.0.1:8765``). The same protocol under its newer name
``foxglove.sdk.v1`` is accepted too: the Foxglove SDK's server (and foxglove_bridge 3)
speaks only that name, and Lichtblick 1.22.1 and later offer it beside the old one. The
SDK's v1 messages are the spec's (serverInfo, advertise, subscribe, messageData), so
the name is the only difference; a client offering both gets ``foxglove.websocket.v1``,
the spec this module implements. It joins the sim's port like the logger
(a MAV_TYPE_LOG heartbeat, so it never counts as a ground station) and serves the same
channels ``auv-gcs log`` writes: ``/mavlink/<sysid>/<compid>/<MSGNAME>`` (JSON, jsonschema)
and the Foxglove topics of :mod:`gcs_tools.foxglove.derived` (``/tf``, ``/vehicle/pose``,
``/reference/path``, ``/mission/waypoints``, ``/log`` ...). A layout made on a log works
live and the other way round. Message times are sim time (the same clock rule).

The protocol subset served: ``serverInfo`` and ``advertise`` on connect, ``advertise`` for
each channel first seen later, ``subscribe`` / ``unsubscribe`` from the client, and binary
``messageData`` frames (opcode 1, uint32 subscription id, uint64 log time in ns, the JSON
payload; little-endian). A new subscription gets the channel's newest message at once
(like a latched topic: the mission's waypoints are on the wire only at upload). A live
view needs no more than a screen refreshes, so a periodic stream (a message with a time
field; NAMED_VALUE_FLOAT per name; the derived pose, location and transforms, /tf per
child frame) is sent at most ``max_rate_hz`` times a wall-clock second, a message being
sent when its slot is due and the others dropped. Events (STATUSTEXT and /log, the mission
protocol, parameters, acknowledgements, the waypoints) are never dropped. The MCAP log is
the complete record. A client that cannot keep up loses its oldest queued frames, never
the server's time.

The pure part (:class:`LiveRouter`: datagrams in, channel messages out) has no sockets and
no clock; :func:`run_live` is the shell (UDP + websockets on one asyncio loop).
"""

from __future__ import annotations

import asyncio
import json
import math
import struct
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from autopilot.link import ids
from autopilot.link.frame import header
from autopilot.link.udp import MavUdp, check_loopback, is_lockstep_header
from gcs_tools.foxglove.derived import (
    TOPIC_LOCATION,
    TOPIC_POSE,
    TOPIC_TF,
    DeriverSettings,
    FoxgloveDeriver,
    load_schema,
)
from gcs_tools.mavjson.codec import FrameDecoder
from gcs_tools.mcaplog.clock import SimClock
from gcs_tools.mcaplog.logger import channel_traits, join_heartbeat

SUBPROTOCOL = "foxglove.websocket.v1"
SDK_SUBPROTOCOL = "foxglove.sdk.v1"      # the Foxglove SDK's name for the same v1 protocol
SUBPROTOCOLS = (SUBPROTOCOL, SDK_SUBPROTOCOL)   # in order of preference
OP_MESSAGE_DATA = 0x01
_DATA_HEADER = struct.Struct("<BIQ")
CLIENT_QUEUE = 1000          # frames queued per client before the oldest are dropped
DRAIN_BATCH = 256            # datagrams handled per wake-up of the event loop


@dataclass(frozen=True)
class LiveSettings:
    """What ``auv-gcs live`` joins and serves (validated on construction).

    Parameters
    ----------
    remote : (str, int)
        The sim's loopback endpoint, joined with a heartbeat every second.
    ws_host, ws_port : str, int
        Where the WebSocket server listens: a loopback address; port 0 = any free port.
    max_rate_hz : float
        Most messages per channel and wall-clock second sent to clients.
    clock_sources : tuple of (int, int)
        Sources whose time fields are sim time (as for the logger).
    sysid, compid : int
        Its own MAVLink ids (the logger's: GCS system, MAV_COMP_ID_LOG).
    signing_key : bytes or None
        MAVLink 2 signing key for its join heartbeat; what it receives is served signed or
        not, unverified, as the logger records it.
    """

    remote: tuple[str, int] = (ids.LOOPBACK, ids.DEFAULT_PORT)
    ws_host: str = ids.LOOPBACK
    ws_port: int = 8765
    max_rate_hz: float = 30.0
    clock_sources: tuple[tuple[int, int], ...] = (
        (ids.SIM_SYSID, ids.SIM_COMPID), (ids.VEHICLE_SYSID, ids.VEHICLE_COMPID))
    sysid: int = ids.GCS_SYSID
    compid: int = ids.LOGGER_COMPID
    deriver: DeriverSettings = field(default_factory=DeriverSettings)
    signing_key: bytes | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        check_loopback(self.remote[0])
        check_loopback(self.ws_host)
        if not (isinstance(self.ws_port, int) and 0 <= self.ws_port < 65536):
            raise ValueError(f"ws_port: expected 0..65535, got {self.ws_port!r}")
        if not (isinstance(self.max_rate_hz, int | float) and math.isfinite(self.max_rate_hz)
                and self.max_rate_hz > 0):
            raise ValueError(f"max_rate_hz: expected a positive number of messages per "
                             f"second, got {self.max_rate_hz!r}")


@dataclass
class Channel:
    """One advertised channel (fields as in the protocol's ``advertise``)."""

    id: int
    topic: str
    schema_name: str
    schema: str
    encoding: str = "json"
    schema_encoding: str = "jsonschema"

    def advertisement(self) -> dict:
        return {"id": self.id, "topic": self.topic, "encoding": self.encoding,
                "schemaName": self.schema_name, "schema": self.schema,
                "schemaEncoding": self.schema_encoding}


class LiveRouter:
    """MAVLink datagrams to channel messages, rate limited per channel.

    ``feed(data, wall_s)`` returns ``[(channel, log_time_ns, payload), ...]`` to send; a
    channel seen for the first time is created and passed to ``on_new_channel`` first.
    ``wall_s`` is any monotonic clock in seconds (only differences matter).
    """

    def __init__(self, settings: LiveSettings,
                 on_new_channel: Callable[[Channel], None] = lambda ch: None) -> None:
        self.settings = settings
        self.on_new_channel = on_new_channel
        self.period_s = 1.0 / settings.max_rate_hz
        self._decoder = FrameDecoder()
        self.clock = SimClock(settings.clock_sources)
        self._deriver = FoxgloveDeriver(settings.deriver)
        # (sysid, compid, msgid) -> (channel, advances clock, feeds deriver, rate-limit
        # key function or None: messages without a time field are events, never dropped)
        self._by_key: dict[tuple[int, int, int], tuple] = {}
        self._by_topic: dict[str, Channel] = {}
        self._next_wall: dict[object, float] = {}   # rate-limit key -> earliest next send
        self.channels: list[Channel] = []
        self.messages = 0
        self.sent = 0
        self.skipped = 0

    def _new_channel(self, topic: str, schema_name: str, schema: str) -> Channel:
        ch = Channel(len(self.channels) + 1, topic, schema_name, schema)
        self.channels.append(ch)
        self._by_topic[topic] = ch
        self.on_new_channel(ch)
        return ch

    def _mavlink(self, sysid: int, compid: int, codec) -> tuple:
        topic, schema, advances, derive = channel_traits(sysid, compid, codec, self.clock,
                                                         self._deriver)
        ch = self._new_channel(topic, codec.schema_name, schema)
        limit = None
        if codec.time_index is not None:          # a periodic stream
            named = [f.item_offset for f in codec.fields if f.name == "name"]
            if named:                             # NAMED_VALUE_FLOAT s1, s2 ...: per name
                limit = lambda values, cid=ch.id, k=named[0]: (cid, values[k])  # noqa: E731
            else:
                limit = lambda values, cid=ch.id: cid                          # noqa: E731
        entry = (ch, advances, derive, limit)
        self._by_key[(sysid, compid, codec.msgid)] = entry
        return entry

    def _derived(self, topic: str, schema_name: str) -> Channel:
        ch = self._by_topic.get(topic)
        if ch is None:
            ch = self._new_channel(topic, schema_name, load_schema(schema_name).decode())
        return ch

    def _due(self, key: object, wall_s: float) -> bool:
        nxt = self._next_wall.get(key, 0.0)
        if wall_s < nxt:
            return False
        self._next_wall[key] = max(nxt + self.period_s, wall_s)
        return True

    @staticmethod
    def _derived_key(topic: str, payload: bytes) -> object:
        """Rate-limit key of a derived message, None if it is never dropped: the vehicle's
        pose and location by topic; /tf by topic and child frame, so the rare world -> ned
        transform is never crowded out by the vehicle's; the rest (/log, the mission's
        waypoints, the reference path, which the deriver already thins) not at all."""
        if topic == TOPIC_TF:
            i = payload.find(b'"child_frame_id":"')
            return (topic, payload[i + 18:payload.find(b'"', i + 18)] if i >= 0 else b"")
        return topic if topic in (TOPIC_POSE, TOPIC_LOCATION) else None

    def feed(self, data: bytes, wall_s: float) -> list[tuple[Channel, int, bytes]]:
        """Decode one datagram; the channel messages due now.

        A datagram of the lockstep loop (the sim's per-step state, the per-step actuator
        command; tens of thousands a second in lockstep) whose channel is not due is
        dropped after a look at its header, undecoded."""
        h = header(data)
        if h is not None and is_lockstep_header(h):
            entry = self._by_key.get((h.sysid, h.compid, h.msgid))
            if entry is not None and not entry[2] and entry[3] is not None \
                    and wall_s < self._next_wall.get(entry[0].id, 0.0):
                self.skipped += 1
                return []
        out: list[tuple[Channel, int, bytes]] = []
        for sysid, compid, _seq, codec, values in self._decoder.decode(data):
            self.messages += 1
            entry = self._by_key.get((sysid, compid, codec.msgid))
            if entry is None:
                entry = self._mavlink(sysid, compid, codec)
            ch, advances, derive, limit = entry
            now = (self.clock.observe(values[codec.time_index] * codec.time_scale_ns)
                   if advances else self.clock.now_ns)
            if limit is None or self._due(limit(values), wall_s):
                out.append((ch, now, codec.json_bytes(values)))
            if derive:     # the deriver keeps state (paths, waypoints): feed it every message
                for topic, schema, payload in self._deriver.feed(
                        sysid, compid, codec.name, codec.as_dict(values), now):
                    dch = self._derived(topic, schema)
                    key = self._derived_key(topic, payload)
                    if key is None or self._due(key, wall_s):
                        out.append((dch, now, payload))
        self.sent += len(out)
        return out


def message_data(subscription_id: int, log_time_ns: int, payload: bytes) -> bytes:
    """A binary ``messageData`` frame (spec: opcode 0x01, uint32 subscription id, uint64
    timestamp in ns, payload; little-endian)."""
    return _DATA_HEADER.pack(OP_MESSAGE_DATA, subscription_id, log_time_ns & (2**64 - 1)) \
        + payload


class _Client:
    def __init__(self, ws) -> None:
        self.ws = ws
        self.subs: dict[int, int] = {}          # subscription id -> channel id
        self.queue: asyncio.Queue = asyncio.Queue(CLIENT_QUEUE)
        self.dropped = 0

    def put(self, frame) -> None:
        if self.queue.full():
            self.queue.get_nowait()              # a slow client loses its oldest frame
            self.dropped += 1
        self.queue.put_nowait(frame)


class LiveServer:
    """The WebSocket side: clients, their subscriptions and their send queues."""

    def __init__(self, name: str = "auv-gcs live") -> None:
        self.name = name
        self.channels: dict[int, Channel] = {}
        self.clients: set[_Client] = set()
        self.last: dict[int, tuple[int, bytes]] = {}   # channel id -> newest (t_ns, payload)

    def info(self) -> str:
        return json.dumps({"op": "serverInfo", "name": self.name, "capabilities": [],
                           "supportedEncodings": [], "metadata": {},
                           "sessionId": str(time.time_ns())})

    def advertise(self, ch: Channel) -> None:
        self.channels[ch.id] = ch
        text = json.dumps({"op": "advertise", "channels": [ch.advertisement()]})
        for c in self.clients:
            c.put(text)

    def publish(self, ch: Channel, log_time_ns: int, payload: bytes) -> None:
        self.last[ch.id] = (log_time_ns, payload)
        for c in self.clients:
            for sub_id, cid in c.subs.items():
                if cid == ch.id:
                    c.put(message_data(sub_id, log_time_ns, payload))

    def _on_client_text(self, c: _Client, text: str) -> None:
        try:
            msg = json.loads(text)
        except ValueError:
            return
        op = msg.get("op")
        if op == "subscribe":
            for s in msg.get("subscriptions", []):
                if isinstance(s, dict) and s.get("channelId") in self.channels \
                        and isinstance(s.get("id"), int):
                    c.subs[s["id"]] = s["channelId"]
                    # the newest message at once: mission waypoints are sent on upload
                    # only, and a view opened mid-mission must still show them
                    if s["channelId"] in self.last:
                        c.put(message_data(s["id"], *self.last[s["channelId"]]))
        elif op == "unsubscribe":
            for sub_id in msg.get("subscriptionIds", []):
                c.subs.pop(sub_id, None)

    async def handle(self, ws) -> None:
        """One client connection (the websockets handler)."""
        c = _Client(ws)
        # queued and registered without an await between: a channel created meanwhile is
        # advertised to this client too, after these
        c.put(self.info())
        if self.channels:
            c.put(json.dumps({"op": "advertise", "channels": [
                ch.advertisement() for ch in self.channels.values()]}))
        self.clients.add(c)
        sender = asyncio.ensure_future(self._send_loop(c))
        try:
            async for text in ws:
                if isinstance(text, str):
                    self._on_client_text(c, text)
        except Exception:     # a client that vanishes mid-frame ends its connection only
            pass
        finally:
            self.clients.discard(c)
            sender.cancel()

    @staticmethod
    async def _send_loop(c: _Client) -> None:
        try:
            while True:
                await c.ws.send(await c.queue.get())
        except Exception:
            pass


async def _serve(settings: LiveSettings, stop: threading.Event, ready: Callable[[int], None],
                 status: Callable[[LiveRouter, LiveServer], None] | None) -> None:
    import websockets

    server = LiveServer()
    router = LiveRouter(settings, server.advertise)
    loop = asyncio.get_running_loop()
    with MavUdp(settings.remote, settings.sysid, settings.compid, key=settings.signing_key,
                verify=False) as udp:
        def on_readable() -> None:
            wall = time.monotonic()
            for k, data in enumerate(udp.datagrams(0.0), 1):
                for ch, t_ns, payload in router.feed(data, wall):
                    server.publish(ch, t_ns, payload)
                if k >= DRAIN_BATCH:      # let the WebSocket side run; called again at once
                    break

        loop.add_reader(udp.sock.fileno(), on_readable)
        try:
            async with websockets.serve(server.handle, settings.ws_host, settings.ws_port,
                                        subprotocols=list(SUBPROTOCOLS),
                                        compression=None) as ws_server:
                ready(ws_server.sockets[0].getsockname()[1])
                next_beat = 0.0
                while not stop.is_set():         # checked every 0.1 s
                    now = time.monotonic()
                    if now >= next_beat:
                        next_beat = now + 1.0
                        join_heartbeat(udp)
                        if status is not None:
                            status(router, server)
                    await asyncio.sleep(0.1)
        finally:
            loop.remove_reader(udp.sock.fileno())


def run_live(settings: LiveSettings, stop: threading.Event | None = None,
             ready: Callable[[int], None] = lambda port: None,
             status_stream=None) -> None:
    """Serve until ``stop`` is set. ``ready(port)`` is called once the WebSocket server
    listens; with ``status_stream`` a status line is written to it every second."""
    stop = stop if stop is not None else threading.Event()

    def status(router: LiveRouter, server: LiveServer) -> None:
        dropped = sum(c.dropped for c in server.clients)
        status_stream.write(f"live: {len(server.clients)} client(s), {len(router.channels)} "
                            f"channels, {router.messages} MAVLink messages in, {router.sent} "
                            f"sent, sim {router.clock.now_ns / 1e9:.1f} s"
                            + (f", {dropped} dropped for slow clients" if dropped else "")
                            + "\n")
        status_stream.flush()

    asyncio.run(_serve(settings, stop, ready, status if status_stream is not None else None))


__all__ = ["SDK_SUBPROTOCOL", "SUBPROTOCOL", "SUBPROTOCOLS", "Channel", "LiveRouter",
           "LiveServer", "LiveSettings", "message_data", "run_live"]

if __name__ == "__main__":   # pragma: no cover - use `auv-gcs live`
    sys.exit("use: auv-gcs live")
