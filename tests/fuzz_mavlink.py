"""A seeded MAVLink fuzzer for the SITL network, and a bounded session that runs it.

:class:`MavlinkFuzzer` generates datagrams from ``random.Random(seed)`` alone, so a seed
names a stream (``python tests/fuzz_mavlink.py --seed 3 --dump 40`` prints it):

- well-formed MAVLink 2 frames (correct CRC, any message id) of every message type of
  pymavlink's common dialect (``mavlink_map``, cycled in a shuffled order so that every type
  is sent once per cycle), with extreme field values: NaN, +-inf, 1e38, 1e15, the limits of
  each integer type (0, max, -1 for signed), empty, full-length and non-ASCII char[N]
  strings, arrays filled with extremes; target_system/target_component aimed at the vehicle
  (1/1) or broadcast (0) most of the time;
- COMMAND_LONG / COMMAND_INT: half of them the commands the vehicle handles (weighted),
  most of the rest every common MAV_CMD number in a shuffled cycle, a few random numbers;
  each parameter either extreme or plausible for its command (a plausible value reaches
  the code behind the first check);
- the mission protocol: MISSION_COUNT (small and huge counts) whose items are generated at
  once and served by :meth:`MavlinkFuzzer.answer` when the vehicle requests them, items with
  extreme parameters and positions (near, 1000 km away, int32 limits), stray items, request,
  clear, set-current and ack messages;
- PARAM_SET of every parameter name the vehicle lists (given to the constructor) with
  extreme values, PARAM_REQUEST_READ with extreme indices; SET_POSITION_TARGET_LOCAL_NED,
  SET_POSITION_TARGET_GLOBAL_INT and SET_MODE;
- garbage datagrams: random bytes, truncated frames, bad CRCs, MAVLink 1 frames (good and
  bad), bad headers (signed flag without signature, wrong length, unknown incompat flags),
  magic-byte storms, several frames per datagram, empty and oversized datagrams up to
  65507 bytes (the largest UDP/IPv4 payload). (Random bytes may hold frames of unknown
  message ids, whose CRC nobody can check; a random frame that passes a known CRC is a
  one-in-65536 event per candidate and not avoided.)

Every frame is sent as a ground station: system 255, component 190. The sim's ids (250/191)
and the vehicle's (1/1) are never used: spoofing them is a different attack, which MAVLink 2
signing answers (docs/signing.md); on an unsigned link the vehicle trusts the frames of its
own and the sim's ids. :class:`MavlinkFuzzer` refuses those source ids.

:class:`FuzzSession` sends a fuzzer's stream to the sim's hub at a bounded rate for a
bounded time and watches the vehicle: its heartbeat gaps (kernel receive timestamps), a
PARAM_REQUEST_READ probe every few seconds, the handler-exception counter (a
NAMED_VALUE_FLOAT whose name starts with ``hdl_err``, when the vehicle sends one), the
processes' exits and RSS. It starts and stops no process (tests/test_fuzz.py does).
"""

from __future__ import annotations

import argparse
import collections
import functools
import math
import random
import select
import socket
import struct
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mav

from autopilot.geo import DEFAULT_ORIGIN_DEG
from autopilot.link.udp import is_lockstep_traffic, set_buffers

GCS_SRC = (255, 190)
VEHICLE = (1, 1)
FORBIDDEN_SRC_SYSIDS = (1, 250)      # the vehicle and the sim: signing's business
MAX_UDP_PAYLOAD = 65507              # 65535 - 8 (UDP header) - 20 (IPv4 header)

NAN = float("nan")
INF = float("inf")
FLT_MAX = 3.4028234663852886e38
DBL_MAX = sys.float_info.max

FLOAT_EXTREMES = (NAN, INF, -INF, 1e38, -1e38, FLT_MAX, -FLT_MAX, 1e30, 1e15, -1e15, 1e7,
                  -1e7, 1e6, 65536.0, 2.0 ** 31, -(2.0 ** 31), 2.0 ** 32, 0.0, -0.0, 1.0, -1.0,
                  0.5, 7.9, 1e-45, 1e-38, 1e-6)
DOUBLE_EXTREMES = FLOAT_EXTREMES + (1e300, -1e300, DBL_MAX, -DBL_MAX, 5e-324)

INT_RANGES = {
    "int8_t": (-(2 ** 7), 2 ** 7 - 1), "uint8_t": (0, 2 ** 8 - 1),
    "int16_t": (-(2 ** 15), 2 ** 15 - 1), "uint16_t": (0, 2 ** 16 - 1),
    "int32_t": (-(2 ** 31), 2 ** 31 - 1), "uint32_t": (0, 2 ** 32 - 1),
    "int64_t": (-(2 ** 63), 2 ** 63 - 1), "uint64_t": (0, 2 ** 64 - 1),
}

FAMILIES = ("any_type", "command", "mission", "param", "guided", "garbage")
DEFAULT_WEIGHTS = {"any_type": 0.38, "command": 0.22, "mission": 0.12, "param": 0.10,
                   "guided": 0.08, "garbage": 0.10}

# Commands the vehicle handles (autopilot/vehicle/core.py), with their share of the
# COMMAND_LONG / COMMAND_INT picks that go to handled commands.
HANDLED_COMMANDS = {
    mav.MAV_CMD_DO_SET_MODE: 3, mav.MAV_CMD_SET_MESSAGE_INTERVAL: 3,
    mav.MAV_CMD_REQUEST_MESSAGE: 3, mav.MAV_CMD_DO_REPOSITION: 3,
    mav.MAV_CMD_MISSION_START: 2, mav.MAV_CMD_COMPONENT_ARM_DISARM: 2,
    mav.MAV_CMD_DO_SET_MISSION_CURRENT: 2, mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: 1,
    mav.MAV_CMD_DO_CHANGE_SPEED: 1, mav.MAV_CMD_NAV_LOITER_UNLIM: 1,
}
ALL_COMMANDS = tuple(sorted(k for k, v in mav.enums["MAV_CMD"].items()
                            if not v.name.endswith("_ENUM_END")))
STREAM_IDS = (1, 24, 30, 32, 33, 42, 49, 62, 85, 148, 242, 251, 0, 65535)
MISSION_COMMANDS = {16: 30, 17: 15, 18: 10, 19: 10, 178: 10}   # weights; others: 25 in all
GLOBAL_FRAMES = (0, 3, 5, 6, 10, 11)
LOCAL_FRAMES = (1, 4, 7, 8, 9, 12, 20, 21)
RADII_M = (20.0, 50.0, 1e3, 1e4, 1e5, 1e6, 1e7, 1e15, -1e6, -20.0, 0.0)
FAR_M = (10.0, -50.0, 200.0, 1e3, 1e4, 2e5, 1e6, 1e7, 1e15, -1e15, 0.0)
DEG_OFFSETS = (0.0, 1e-4, -1e-4, 1e-3, -1e-3, 0.01, -0.01, 1.0, -1.0, 9.0, -9.0, 100.0)


@functools.cache
def _mav_names(enum: str) -> dict[int, str]:
    return {k: v.name for k, v in mav.enums.get(enum, {}).items()
            if not v.name.endswith("_ENUM_END")}


CMD_NAMES = _mav_names("MAV_CMD")


@dataclass(frozen=True)
class FuzzDatagram:
    """One datagram of the stream: its family, kind (message type or garbage kind), bytes,
    and a short description of what it holds (for failure reports)."""

    family: str
    kind: str
    data: bytes
    what: str
    index: int = -1


def _short(value) -> str:
    if isinstance(value, bytes | bytearray):
        return f"b[{len(value)}]{bytes(value[:12])!r}" if len(value) > 12 else repr(bytes(value))
    if isinstance(value, list | tuple):
        if len(value) > 4 and len(set(map(repr, value))) == 1:
            return f"[{_short(value[0])}]*{len(value)}"
        return "[" + ",".join(_short(v) for v in value[:6]) + (",..]" if len(value) > 6 else "]")
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def describe(msg) -> str:
    """A one-line summary of a pymavlink message: type and every field (short form)."""
    parts = []
    for name in msg.fieldnames:
        raw = getattr(msg, f"_{name}_raw", None)
        value = raw if raw is not None else getattr(msg, name)
        if name == "command" and isinstance(value, int):
            parts.append(f"command={CMD_NAMES.get(value, value)}")
        else:
            parts.append(f"{name}={_short(value)}")
    text = f"{msg.get_type()} " + " ".join(parts)
    return text if len(text) <= 400 else text[:397] + "..."


class MavlinkFuzzer:
    """Seeded generator of fuzz datagrams (see the module docstring).

    Parameters
    ----------
    seed : int
        Seed of ``random.Random``; the stream of :meth:`next` depends on it alone.
    param_names : sequence of str
        Parameter ids the vehicle lists (PARAM_REQUEST_LIST); PARAM_SET aims at them.
    src : (int, int)
        Source system and component (default a ground station, 255/190).
    origin_deg : (float, float)
        Latitude and longitude of the vehicle's local origin (near and far targets).
    weights : dict, optional
        Share of each family in :data:`FAMILIES` (default :data:`DEFAULT_WEIGHTS`).
    """

    def __init__(self, seed: int, param_names: Sequence[str] = (), src=GCS_SRC,
                 origin_deg: tuple[float, float] = DEFAULT_ORIGIN_DEG,
                 weights: dict[str, float] | None = None) -> None:
        if src[0] in FORBIDDEN_SRC_SYSIDS:
            raise ValueError(f"source system {src[0]} is the vehicle's or the sim's: spoofing "
                             "them is for signing to stop, not this fuzzer's business")
        self.seed = seed
        self.rng = random.Random(seed)
        self.param_names = tuple(param_names)
        self.src = tuple(src)
        self.origin = origin_deg
        w = dict(DEFAULT_WEIGHTS if weights is None else weights)
        self.families = tuple(f for f in FAMILIES if w.get(f, 0) > 0)
        self.family_weights = tuple(w[f] for f in self.families)
        self.mav = mav.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
        self.types = sorted(mav.mavlink_map.values(), key=lambda cls: cls.id)
        self._cycle: list = []
        self._cmd_cycle: list[int] = []
        self.index = 0
        self.sent_families: collections.Counter = collections.Counter()
        self.sent_kinds: collections.Counter = collections.Counter()
        self.cycles_completed = 0
        # The mission upload under way: items served by answer(), when each was last sent.
        self.upload_items: list[FuzzDatagram] = []
        self.upload_sent: dict[int, float] = {}

    # ------------------------------------------------------------------ values
    def _int(self, ftype: str, extreme: float = 0.75) -> int:
        lo, hi = INT_RANGES[ftype]
        r = self.rng
        if r.random() < extreme:
            pool = [lo, hi, 0, 1, hi - 1, hi // 2 + 1, lo + 1]
            if lo < 0:
                pool += [-1, lo // 2]
            return r.choice(pool)
        return r.randint(lo, hi) if r.random() < 0.3 else r.randint(max(lo, 0), min(hi, 10))

    def _float(self, double: bool = False, extreme: float = 0.75) -> float:
        r = self.rng
        if r.random() < extreme:
            return r.choice(DOUBLE_EXTREMES if double else FLOAT_EXTREMES)
        return r.uniform(-100.0, 100.0)

    def _chars(self, n: int) -> bytes:
        r = self.rng
        kind = r.randrange(8)
        if kind == 0:
            return b""
        if kind == 1:
            return b"A" * n                                   # filled, no terminator
        if kind == 2:
            return bytes(r.randrange(0x80, 0x100) for _ in range(n))   # not ASCII
        if kind == 3:
            return r.randbytes(n)                             # NULs in the middle too
        if kind == 4:
            return ("\u00e9\u4e2d" * n).encode()[:n]          # UTF-8 cut mid-character
        if kind == 5:
            return b"\x00" * n
        if kind == 6 and self.param_names:
            return r.choice(self.param_names).encode()[:n]
        return (b"%s%n\\x00../" * n)[:n]                    # format and path tricks

    def _value(self, cls, name: str, ftype: str, length: int):
        r = self.rng
        if ftype == "char":
            return self._chars(length) if length else bytes([r.randrange(256)])
        enum = cls.fieldenums_by_name.get(name)

        def one():
            if name == "target_system":
                x = r.random()
                return VEHICLE[0] if x < 0.45 else 0 if x < 0.8 else self._int(ftype)
            if name == "target_component":
                x = r.random()
                return VEHICLE[1] if x < 0.5 else 0 if x < 0.85 else self._int(ftype)
            if ftype in INT_RANGES:
                if enum and r.random() < 0.4:
                    lo, hi = INT_RANGES[ftype]
                    values = [v for v in _mav_names(enum) if lo <= v <= hi]
                    if values:
                        return r.choice(values)
                return self._int(ftype)
            return self._float(double=ftype == "double")
        if not length:
            return one()
        mode = r.randrange(3)
        if mode == 0:
            v = one()
            return [v] * length                              # filled with one extreme
        if mode == 1:
            return [one() for _ in range(length)]
        return [0] * length if ftype in INT_RANGES else [0.0] * length

    def _fields(self, cls) -> dict:
        lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
        return {name: self._value(cls, name, ftype, lengths[name])
                for name, ftype in zip(cls.fieldnames, cls.fieldtypes, strict=True)}

    # ------------------------------------------------------------------ frames
    def _pack(self, msg, force_v1: bool = False) -> bytes:
        data = msg.pack(self.mav, force_mavlink1=force_v1)
        self.mav.seq = (self.mav.seq + 1) % 256
        return data

    def _datagram(self, family: str, msg) -> FuzzDatagram:
        return FuzzDatagram(family, msg.get_type(), self._pack(msg), describe(msg))

    def message(self, cls, **fixed):
        """A message of class ``cls`` with generated fields, ``fixed`` ones as given."""
        kw = self._fields(cls)
        kw.update(fixed)
        return cls(**kw)

    def _next_type(self):
        if not self._cycle:
            if self.index:
                self.cycles_completed += 1
            self._cycle = list(self.types)
            self.rng.shuffle(self._cycle)
        return self._cycle.pop()

    # ------------------------------------------------------------------ families
    def _any_type(self) -> FuzzDatagram:
        return self._datagram("any_type", self.message(self._next_type()))

    def _param_value(self) -> float:
        pools = (0.0, 1.0, -1.0, 2.0, 3.0, 5.0, 0.5, 0.001, 1e-6, 100.0, -100.0, 1e6, 1e30)
        return self.rng.choice(pools) if self.rng.random() < 0.5 else self._float()

    def _cmd_params(self, cmd: int) -> list[float]:
        """Seven parameters for ``cmd``: each plausible for it or extreme, half and half."""
        r = self.rng
        lat0, lon0 = self.origin
        plausible: dict[int, Sequence[float]] = {}
        if cmd == mav.MAV_CMD_DO_SET_MODE:
            plausible = {0: (1, 1, 209, 217, 0, 65, 255, 256),
                         1: (3, 4, 7, 19, 7.9, 0, 1, 2, 5, 2.0 ** 32, 1e15, -1),
                         2: (0, 0, 0, 4, 3, 1, 7.5)}
        elif cmd == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
            plausible = {0: STREAM_IDS + (-1.0,),
                         1: (0, -1, 1, 1e-3, 100, 1e5, 1e6, 1e9, 1e38, -1e38, -2)}
        elif cmd == mav.MAV_CMD_REQUEST_MESSAGE:
            plausible = {0: (148, 0, 1, 242, 245, 24, 65535, 2.0 ** 24, -1, 1e15, 148.5)}
        elif cmd == mav.MAV_CMD_DO_REPOSITION:
            plausible = {0: (-1, 0, 1, 2, 1e6), 1: (0, 1, 1, 3, 2.0 ** 31),
                         4: tuple(lat0 + d for d in DEG_OFFSETS) + (90.0, -90.0, 90.5),
                         5: tuple(lon0 + d for d in DEG_OFFSETS) + (180.0, -180.0, 181.0)}
        elif cmd == mav.MAV_CMD_MISSION_START:
            plausible = {0: (0, 1, 2, 5, 65535, -1, 1e15, 0.5), 1: (0, 1, 65535, -1)}
        elif cmd == mav.MAV_CMD_COMPONENT_ARM_DISARM:
            plausible = {0: (1, 1, 1, 0, 0.5, 2, -1), 1: (0, 0, 21196, 2989)}
        elif cmd == mav.MAV_CMD_DO_SET_MISSION_CURRENT:
            plausible = {0: (0, 1, 3, -1, 65535, 1e9, 0.5), 1: (0, 1, 0.5)}
        elif cmd == mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            plausible = {0: (1, 0, 2)}
        elif cmd == mav.MAV_CMD_DO_CHANGE_SPEED:
            plausible = {0: (0, 1, 2), 1: (0.5, 1.5, 0, -1, 1e6, 1e38)}
        elif cmd == mav.MAV_CMD_NAV_LOITER_UNLIM:
            plausible = {2: RADII_M}
        return [float(r.choice(plausible[i])) if i in plausible and r.random() < 0.5
                else self._float() for i in range(7)]

    def _pick_command(self) -> int:
        r = self.rng
        x = r.random()
        if x < 0.5:
            cmds, w = zip(*HANDLED_COMMANDS.items(), strict=True)
            return r.choices(cmds, weights=w)[0]
        if x < 0.95:                        # every common MAV_CMD once per shuffled cycle
            if not self._cmd_cycle:
                self._cmd_cycle = list(ALL_COMMANDS)
                r.shuffle(self._cmd_cycle)
            return self._cmd_cycle.pop()
        return r.randrange(2 ** 16)

    def _target(self) -> tuple[int, int]:
        r = self.rng
        x = r.random()
        if x < 0.55:
            return VEHICLE
        if x < 0.9:
            return r.choice(((0, 0), (1, 0), (0, 1)))
        return self._int("uint8_t"), self._int("uint8_t")

    def _command(self) -> FuzzDatagram:
        r = self.rng
        cmd = self._pick_command()
        p = self._cmd_params(cmd)
        ts, tc = self._target()
        if r.random() < 0.6:
            msg = mav.MAVLink_command_long_message(ts, tc, cmd, self._int("uint8_t", 0.3), *p)
        else:
            lat0, lon0 = self.origin
            x, y = p[4], p[5]
            if cmd == mav.MAV_CMD_DO_REPOSITION and r.random() < 0.6:
                x, y = lat0 + r.choice(DEG_OFFSETS), lon0 + r.choice(DEG_OFFSETS)
            xi = self._deg_e7(x) if r.random() < 0.7 else self._int("int32_t")
            yi = self._deg_e7(y) if r.random() < 0.7 else self._int("int32_t")
            frame = r.choice((0, 3, 5, 6, 6, 6, 1, 2, 10, 11, 255)) if r.random() < 0.85 \
                else self._int("uint8_t")
            msg = mav.MAVLink_command_int_message(ts, tc, frame, cmd, self._int("uint8_t", 0.3),
                                                  self._int("uint8_t", 0.3), p[0], p[1], p[2],
                                                  p[3], xi, yi, p[6])
        return self._datagram("command", msg)

    @staticmethod
    def _deg_e7(deg: float) -> int:
        lo, hi = INT_RANGES["int32_t"]
        if not math.isfinite(deg):
            return 0
        return max(lo, min(hi, int(round(deg * 1e7))))

    def _param(self) -> FuzzDatagram:
        r = self.rng
        names = self.param_names or ("CTRL_SCHEME",)
        x = r.random()
        ts, tc = self._target()
        name = r.choice(names).encode() if r.random() < 0.9 else self._chars(16)
        if x < 0.6:
            ptype = mav.MAV_PARAM_TYPE_REAL32 if r.random() < 0.8 else self._int("uint8_t")
            msg = mav.MAVLink_param_set_message(ts, tc, name, self._param_value(), ptype)
        elif x < 0.8:
            index = r.choice((-1, -1, 0, 1, len(names) - 1, len(names), 32767, -32768,
                              r.randrange(-32768, 32768)))
            msg = mav.MAVLink_param_request_read_message(ts, tc, name, index)
        elif x < 0.85:
            msg = mav.MAVLink_param_request_list_message(ts, tc)
        else:
            cls = r.choice((mav.MAVLink_param_ext_set_message,
                            mav.MAVLink_param_ext_request_read_message,
                            mav.MAVLink_param_ext_request_list_message))
            fixed = {"param_id": name} if "param_id" in cls.fieldnames else {}
            msg = self.message(cls, target_system=ts, target_component=tc, **fixed)
        return self._datagram("param", msg)

    def _guided(self) -> FuzzDatagram:
        r = self.rng
        x = r.random()
        ts, tc = self._target()
        if x < 0.6:
            cls = mav.MAVLink_set_position_target_local_ned_message
            frame = mav.MAV_FRAME_LOCAL_NED if r.random() < 0.75 else \
                r.choice((0, 7, 8, 9, 255))
            mask = r.choice((0, 0x0DF8, 0x0FF8, 0xFFFF, 3, 0x0DFC)) if r.random() < 0.8 \
                else self._int("uint16_t")
            px = r.choice(FAR_M) if r.random() < 0.6 else self._float()
            py = r.choice(FAR_M) if r.random() < 0.6 else self._float()
            msg = self.message(cls, target_system=ts, target_component=tc,
                               coordinate_frame=frame, type_mask=mask, x=px, y=py)
        elif x < 0.75:
            lat0, lon0 = self.origin
            msg = self.message(mav.MAVLink_set_position_target_global_int_message,
                               target_system=ts, target_component=tc,
                               coordinate_frame=r.choice((0, 5, 6, 3, 11, 255)),
                               lat_int=self._deg_e7(lat0 + r.choice(DEG_OFFSETS)),
                               lon_int=self._deg_e7(lon0 + r.choice(DEG_OFFSETS)))
        else:
            base = r.choice((1, 1, 209, 217, 0, 129, 255))
            custom = r.choice((3, 4, 7, 19, 0, 1, 5, 2 ** 32 - 1, 2 ** 31)) \
                if r.random() < 0.8 else self._int("uint32_t")
            msg = mav.MAVLink_set_mode_message(ts, base, custom)
        return self._datagram("guided", msg)

    # ------------------------------------------------------------------ mission
    def _mission_item(self, seq: int, legacy: bool, mission_type: int):
        """One mission item (MISSION_ITEM_INT, or MISSION_ITEM if ``legacy``)."""
        r = self.rng
        x = r.random()
        if x < 0.75:
            cmds, w = zip(*MISSION_COMMANDS.items(), strict=True)
            cmd = r.choices(cmds, weights=w)[0]
        elif x < 0.95:
            cmd = r.choice(ALL_COMMANDS)
        else:
            cmd = r.randrange(2 ** 16)
        p = [self._float() for _ in range(4)]
        half = r.random() < 0.5
        if cmd == 16 and half:
            p[0], p[1] = r.choice((0.0, 5.0, 1e6, -1.0)), r.choice((2.0, 0.0, 1e6, -1.0, 1e38))
        elif cmd in (17, 18, 19) and half:
            p[2] = r.choice(RADII_M)
            if cmd == 18:
                p[0] = r.choice((1.0, 0.5, 1e6, 1e15, -1.0, 0.0))
            if cmd == 19:
                p[0] = r.choice((1.0, 120.0, 1e6, 1e9, 1e15, -1.0))
        elif cmd == 178 and half:
            p[0], p[1] = r.choice((0.0, 1.0)), r.choice((0.5, 1.5, 0.0, -1.0, 1e6, 1e38, -2.0))
        lat0, lon0 = self.origin
        y = r.random()
        if y < 0.5:
            frame = r.choice(GLOBAL_FRAMES)
            px, py = lat0 + r.choice(DEG_OFFSETS), lon0 + r.choice(DEG_OFFSETS)
            xi, yi = self._deg_e7(px), self._deg_e7(py)
        elif y < 0.85:
            frame = r.choice(LOCAL_FRAMES[:1] * 4 + LOCAL_FRAMES)
            px, py = r.choice(FAR_M), r.choice(FAR_M)
            lo, hi = INT_RANGES["int32_t"]
            xi = max(lo, min(hi, int(px * 1e4)))
            yi = max(lo, min(hi, int(py * 1e4)))
        else:
            frame = r.choice((2, 255, self._int("uint8_t")))
            px, py = self._float(), self._float()
            xi, yi = self._int("int32_t"), self._int("int32_t")
        z = r.choice((0.0, 5.0, -5.0, 1e6, NAN, INF, 1e38))
        current, auto = r.choice((0, 0, 0, 1, 2, 255)), r.choice((1, 1, 0, 255))
        ts, tc = VEHICLE if r.random() < 0.9 else self._target()
        if legacy:
            fx = px if r.random() < 0.8 else self._float()
            fy = py if r.random() < 0.8 else self._float()
            return mav.MAVLink_mission_item_message(ts, tc, seq, frame, cmd, current, auto,
                                                    *p, fx, fy, z, mission_type)
        return mav.MAVLink_mission_item_int_message(ts, tc, seq, frame, cmd, current, auto,
                                                    *p, xi, yi, z, mission_type)

    def _mission(self) -> FuzzDatagram:
        r = self.rng
        x = r.random()
        mtype = 0 if r.random() < 0.9 else r.choice((1, 2, 255))
        ts, tc = VEHICLE if r.random() < 0.85 else self._target()
        if x < 0.45:                                   # an upload; items on request
            n = r.choice((1, 1, 2, 3, 4, 6))
            legacy = r.random() < 0.2
            self.upload_items = [self._datagram("mission", self._mission_item(s, legacy, mtype))
                                 for s in range(n)]
            self.upload_sent = {}
            msg = mav.MAVLink_mission_count_message(ts, tc, n, mtype)
        elif x < 0.55:                                 # huge counts
            self.upload_items = [self._datagram("mission", self._mission_item(s, False, mtype))
                                 for s in range(3)]
            self.upload_sent = {}
            n = r.choice((65535, 65534, 32768, 10000, 1000, 501, 500))
            msg = mav.MAVLink_mission_count_message(ts, tc, n, mtype)
        elif x < 0.65:                                 # an item nobody asked for
            msg = self._mission_item(self._int("uint16_t"), r.random() < 0.3, mtype)
        elif x < 0.72:
            msg = mav.MAVLink_mission_request_list_message(ts, tc, mtype)
        elif x < 0.80:
            cls = r.choice((mav.MAVLink_mission_request_int_message,
                            mav.MAVLink_mission_request_message))
            msg = cls(ts, tc, self._int("uint16_t"), mtype)
        elif x < 0.84:
            msg = mav.MAVLink_mission_clear_all_message(ts, tc, mtype)
        elif x < 0.92:
            msg = mav.MAVLink_mission_set_current_message(ts, tc, self._int("uint16_t"))
        else:
            msg = self.message(mav.MAVLink_mission_ack_message, target_system=ts,
                               target_component=tc, mission_type=mtype)
        return self._datagram("mission", msg)

    def answer(self, msg, now: float) -> list[FuzzDatagram]:
        """The item a vehicle's MISSION_REQUEST(_INT) to us asks for, from the upload under
        way (none if there is no such item). Uses no randomness: the stream of
        :meth:`next` stays a function of the seed."""
        if msg.get_type() not in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            return []
        if (msg.target_system, msg.target_component) != self.src:
            return []
        if not 0 <= msg.seq < len(self.upload_items):
            return []
        last = self.upload_sent.get(msg.seq)
        if last is not None and now - last < 0.05:
            return []                                  # a duplicate request: just answered
        self.upload_sent[msg.seq] = now
        d = self.upload_items[msg.seq]
        self.sent_families["mission"] += 1
        self.sent_kinds[d.kind] += 1
        return [d]

    # ------------------------------------------------------------------ garbage
    def _random_frame(self) -> bytes:
        cls = self.rng.choice(self.types)
        return self._pack(self.message(cls))

    def _garbage(self) -> FuzzDatagram:
        r = self.rng
        kinds = ("random", "truncated", "bad_crc", "v1", "bad_header", "magic_storm",
                 "multi_frame", "oversized", "empty")
        kind = r.choices(kinds, weights=(22, 15, 15, 10, 10, 5, 12, 8, 3))[0]
        what = kind
        if kind == "random":
            data = r.randbytes(r.choice((1, 2, 10, 12, 20, 64, 280, 300, 1400, 2000)))
        elif kind == "truncated":
            frame = self._random_frame()
            data = frame[:r.randrange(1, len(frame))]
            what = f"truncated to {len(data)} of {len(frame)} bytes"
        elif kind == "bad_crc":
            data = bytearray(self._random_frame())
            data[-r.choice((1, 2))] ^= r.randrange(1, 256)
            data = bytes(data)
        elif kind == "v1":
            cls = r.choice([c for c in self.types if c.id < 256])
            msg = self.message(cls)
            data = self._pack(msg, force_v1=True)
            if r.random() < 0.5:
                data = data[:-1] + bytes([data[-1] ^ 0xA5])
                what = f"v1 bad CRC {msg.get_type()}"
            else:
                what = f"v1 {describe(msg)}"
        elif kind == "bad_header":
            data = bytearray(self._random_frame())
            sub = r.randrange(3)
            if sub == 0:
                data[2] |= 0x01                                # "signed", no signature
                what = "signed flag without signature"
            elif sub == 1:
                data[1] = r.choice((0, 255, max(0, data[1] - 1), min(255, data[1] + 1)))
                what = f"payload length field {data[1]}"
            else:
                data[2] |= r.choice((0x02, 0x80, 0xFE))        # unknown incompat flags
                what = f"incompat flags {data[2]:#x}"
            data = bytes(data)
        elif kind == "magic_storm":
            data = r.choice((b"\xfd", b"\xfe", b"\xfd\x09", b"\xfe\x09")) * r.choice((40, 500))
        elif kind == "multi_frame":
            parts: list[bytes] = []
            while sum(map(len, parts)) < 1200 and len(parts) < r.choice((2, 5, 30)):
                parts.append(self._random_frame())
            data = b"".join(parts)
            what = f"{len(parts)} frames in one datagram"
        elif kind == "oversized":
            size = r.choice((1401, 9000, 65507, MAX_UDP_PAYLOAD))
            sub = r.randrange(3)
            if sub == 0:
                data = r.randbytes(size)
            elif sub == 1:
                data = b"\xfd" * size
            else:
                frame = self._random_frame()
                data = (frame * (size // len(frame) + 1))[:size]
            what = f"oversized {len(data)} bytes ({('random', 'magic', 'frames')[sub]})"
        else:
            data = b""
        return FuzzDatagram("garbage", kind, bytes(data), what)

    # ------------------------------------------------------------------ stream
    def next(self) -> FuzzDatagram:
        """The next datagram of the seeded stream."""
        family = self.rng.choices(self.families, weights=self.family_weights)[0]
        d = {"any_type": self._any_type, "command": self._command, "mission": self._mission,
             "param": self._param, "guided": self._guided, "garbage": self._garbage}[family]()
        d = FuzzDatagram(d.family, d.kind, d.data, d.what, self.index)
        self.index += 1
        self.sent_families[d.family] += 1
        self.sent_kinds[d.kind] += 1
        return d

    def stream(self, n: int) -> list[FuzzDatagram]:
        return [self.next() for _ in range(n)]

    def summary(self) -> str:
        """Datagrams sent per family, and how many of the common dialect's types were sent."""
        types = sum(1 for cls in self.types if self.sent_kinds.get(cls.msgname))
        fams = ", ".join(f"{f} {self.sent_families[f]}" for f in FAMILIES
                         if self.sent_families[f])
        return (f"seed {self.seed}: {sum(self.sent_families.values())} datagrams ({fams}); "
                f"{types} of {len(self.types)} common message types sent")


# ---------------------------------------------------------------------- the session
SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)      # Linux value; == SCM_TIMESTAMPNS


def read_rss_kb(pid: int) -> int | None:
    """VmRSS of process ``pid`` in kB (from /proc/PID/status), None if it is gone."""
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except (OSError, ValueError):
        return None
    return None


@dataclass
class Probe:
    t: float
    what: str
    answered_s: float | None = None


@dataclass
class FuzzReport:
    """What a :class:`FuzzSession` saw (times in s from the session's start)."""

    seed: int
    duration_s: float
    rate_hz: float
    heartbeats: int = 0
    max_heartbeat_gap_s: float = 0.0
    heartbeat_gaps: list[tuple[float, float]] = field(default_factory=list)  # (t, gap) > limit
    probes: list[Probe] = field(default_factory=list)
    hdl_err: list[tuple[float, str, float]] = field(default_factory=list)
    hdl_err_final: float | None = None     # a reading after the stream stopped
    exits: dict[str, tuple[float, int]] = field(default_factory=dict)
    rss_kb: dict[str, list[int | None]] = field(default_factory=dict)   # start, end, peak
    aborted: str | None = None
    acks: collections.Counter = field(default_factory=collections.Counter)
    commands_sent: int = 0
    texts: collections.deque = field(default_factory=lambda: collections.deque(maxlen=40))
    history: collections.deque = field(default_factory=lambda: collections.deque(maxlen=60))
    fuzz_summary: str = ""
    bytes_sent: int = 0

    def rss_growth_mb(self, name: str) -> float | None:
        start, end, _ = self.rss_kb.get(name, (None, None, None))
        return None if start is None or end is None else (end - start) / 1024.0

    def unanswered(self) -> list[Probe]:
        return [p for p in self.probes if p.answered_s is None]

    def lines(self) -> list[str]:
        """The summary printed by the test."""
        out = [self.fuzz_summary,
               f"rate {self.rate_hz:g}/s for {self.duration_s:.1f} s, {self.bytes_sent} bytes; "
               f"COMMAND_ACKs {sum(self.acks.values())} for {self.commands_sent} commands "
               f"({', '.join(f'{_result(k)} {v}' for k, v in sorted(self.acks.items()))})",
               f"vehicle heartbeats {self.heartbeats}, longest gap "
               f"{self.max_heartbeat_gap_s:.2f} s; probes {len(self.probes)}, unanswered "
               f"{len(self.unanswered())}; hdl_err readings {len(self.hdl_err)}"
               + (f" (max {max(v for _, _, v in self.hdl_err):g})" if self.hdl_err else "")]
        for name, kbs in self.rss_kb.items():
            start, end, peak = ("gone" if kb is None else f"{kb / 1024:.1f} MB" for kb in kbs)
            out.append(f"RSS {name}: start {start}, end {end}, peak {peak}")
        for name, (t, rc) in self.exits.items():
            out.append(f"EXIT {name} at t = {t:.2f} s, return code {rc}")
        if self.aborted:
            out.append(f"ABORTED: {self.aborted}")
        return out


def _result(code: int) -> str:
    entry = mav.enums["MAV_RESULT"].get(code)
    return entry.name.replace("MAV_RESULT_", "") if entry is not None else str(code)


class FuzzSession:
    """Send a fuzzer's stream to the sim's hub at ``rate_hz`` for ``duration_s`` of wall
    time and watch the vehicle (see :class:`FuzzReport`).

    ``processes`` maps a name to a ``subprocess.Popen`` whose exit ends the session and whose
    RSS is read at the start, every ``sample_s`` and at the end; an RSS growth above
    ``rss_abort_mb`` also ends it (so that a run-away allocation cannot take the machine).
    Every ``probe_every_s`` the stream pauses ``drain_s`` (so that no answer to the fuzz's
    own parameter traffic is taken for the probe's), a PARAM_REQUEST_READ is sent and its
    PARAM_VALUE awaited up to ``probe_timeout_s``.
    """

    def __init__(self, port: int, fuzzer: MavlinkFuzzer, processes: dict, duration_s: float,
                 rate_hz: float = 250.0, probe_every_s: float = 3.0,
                 probe_timeout_s: float = 2.0, drain_s: float = 0.25,
                 heartbeat_limit_s: float = 1.5, rss_abort_mb: float = 1000.0,
                 sample_s: float = 0.5, log: Callable[[str], None] | None = None) -> None:
        self.port = port
        self.fuzzer = fuzzer
        self.procs = processes
        self.duration_s = duration_s
        self.rate_hz = rate_hz
        self.probe_every_s = probe_every_s
        self.probe_timeout_s = probe_timeout_s
        self.drain_s = drain_s
        self.heartbeat_limit_s = heartbeat_limit_s
        self.rss_abort_mb = rss_abort_mb
        self.sample_s = sample_s
        self.log = log or (lambda text: None)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        set_buffers(self.sock)
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
            self.kernel_stamps = True
        except OSError:
            self.kernel_stamps = False
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.hub = ("127.0.0.1", port)
        self.own = mav.MAVLink(None, srcSystem=fuzzer.src[0], srcComponent=fuzzer.src[1])
        self.report = FuzzReport(fuzzer.seed, duration_s, rate_hz)
        self.probe_rng = random.Random(fuzzer.seed ^ 0x5EED)
        self._last_hb: float | None = None
        self._t0 = 0.0
        self._probe: Probe | None = None
        self._probe_match: tuple[str, int] | None = None
        self._param_values: collections.deque = collections.deque(maxlen=2000)
        self._candidates: list[float] = []

    # -- network ---------------------------------------------------------------------
    def _send(self, data: bytes) -> None:
        try:
            self.sock.sendto(data, self.hub)
            self.report.bytes_sent += len(data)
        except OSError:
            pass   # e.g. EMSGSIZE would be a fuzzer bug; ECONNREFUSED: the sim is gone

    def _send_msg(self, msg) -> None:
        data = msg.pack(self.own)
        self.own.seq = (self.own.seq + 1) % 256
        self._send(data)

    def _recv(self, timeout: float) -> None:
        """Receive (up to ``timeout`` s for the first datagram) and handle what waits."""
        if timeout > 0 and not select.select((self.sock,), (), (), timeout)[0]:
            return
        budget = time.monotonic() + 0.02      # a flooding vehicle must not stall the session
        while time.monotonic() < budget:
            try:
                data, anc, _flags, _addr = self.sock.recvmsg(65535, 64)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                continue
            stamp = time.time()
            for level, kind, payload in anc:
                if level == socket.SOL_SOCKET and kind == SO_TIMESTAMPNS and len(payload) >= 16:
                    sec, nsec = struct.unpack("qq", payload[:16])
                    stamp = sec + nsec * 1e-9
            if is_lockstep_traffic(data):     # the sim's per-step state, HIL_ACTUATOR_CONTROLS
                continue
            parser = mav.MAVLink(None)        # one per datagram: no state across datagrams
            parser.robust_parsing = True
            try:
                msgs = parser.parse_buffer(data) or []
            except Exception:
                continue
            for m in msgs:
                self._on_message(m, stamp)

    def _on_message(self, m, stamp: float) -> None:
        mtype = m.get_type()
        if mtype == "BAD_DATA" or (m.get_srcSystem(), m.get_srcComponent()) != VEHICLE:
            return
        rep = self.report
        t = stamp - self._t0
        if mtype == "HEARTBEAT":
            rep.heartbeats += 1
            if self._last_hb is not None:
                self._gap(stamp - self._last_hb, t)
            self._last_hb = stamp
        elif mtype == "COMMAND_ACK":
            if (m.target_system, m.target_component) in (self.fuzzer.src, (0, 0)):
                rep.acks[m.result] += 1
        elif mtype == "STATUSTEXT":
            rep.texts.append(f"{t:6.2f} {m.text}")
        elif mtype == "NAMED_VALUE_FLOAT":
            name = m.name if isinstance(m.name, str) else m.name.decode(errors="replace")
            if name.startswith("hdl_err"):
                rep.hdl_err.append((t, name, m.value))
        elif mtype == "PARAM_VALUE":
            self._param_values.append((stamp, m.param_id))
            probe = self._probe
            if probe is not None and probe.answered_s is None and self._probe_match is not None:
                name, index = self._probe_match
                if m.param_id == name and (index < 0 or m.param_index == index):
                    self._candidates.append(stamp)
        elif mtype in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            for d in self.fuzzer.answer(m, time.monotonic()):
                self._send(d.data)
                rep.history.append(f"{t:6.2f} answer {d.what}")

    def _gap(self, gap: float, t: float) -> None:
        rep = self.report
        rep.max_heartbeat_gap_s = max(rep.max_heartbeat_gap_s, gap)
        if gap > self.heartbeat_limit_s:
            rep.heartbeat_gaps.append((t, gap))

    # -- watching --------------------------------------------------------------------
    def _sample(self, final: bool = False) -> None:
        rep = self.report
        for name, p in self.procs.items():
            rss = read_rss_kb(p.pid) if p.poll() is None else None
            start, end, peak = rep.rss_kb.setdefault(name, [rss, None, rss])
            if rss is not None:
                rep.rss_kb[name][2] = max(peak or 0, rss)
                if final:
                    rep.rss_kb[name][1] = rss
                if start is not None and (rss - start) / 1024 > self.rss_abort_mb \
                        and rep.aborted is None:
                    rep.aborted = (f"{name} grew by {(rss - start) / 1024:.0f} MB "
                                   f"(> {self.rss_abort_mb:g} MB): stopped the fuzz")
            if p.poll() is not None and name not in rep.exits:
                rep.exits[name] = (time.time() - self._t0, p.returncode)
                rep.aborted = rep.aborted or f"{name} exited ({p.returncode})"

    def _check_probe(self, now_wall: float) -> None:
        """Take a matching PARAM_VALUE as the probe's answer if it came alone: at most two
        other parameters within ``ISOLATION_S`` of it. A PARAM_REQUEST_LIST answer holds
        every parameter in one burst, so a vehicle still working off a backlog of the fuzz's
        list requests does not pass the probe with one of those."""
        probe = self._probe
        keep = []
        for stamp in self._candidates:
            if probe is None or probe.answered_s is not None:
                break
            if now_wall < stamp + self.ISOLATION_S:
                keep.append(stamp)
                continue
            others = sum(1 for t, _ in self._param_values
                         if abs(t - stamp) <= self.ISOLATION_S) - 1
            if others <= 2:
                probe.answered_s = stamp - self._t0 - probe.t
        self._candidates = keep if probe is not None and probe.answered_s is None else []

    ISOLATION_S = 0.05

    def _start_probe(self, now_wall: float) -> None:
        r = self.probe_rng
        names = self.fuzzer.param_names or ("CTRL_SCHEME",)
        if r.random() < 0.5:
            name, index = r.choice(names), -1
        else:
            index = r.randrange(len(names))
            name = names[index]
        self._probe = Probe(now_wall - self._t0, f"{name}" + (f" #{index}" if index >= 0 else ""))
        self._probe_match = (name, index)
        self._candidates = []
        self.report.probes.append(self._probe)
        self._send_msg(mav.MAVLink_param_request_read_message(
            VEHICLE[0], VEHICLE[1], name.encode() if index < 0 else b"", index))

    def heartbeat(self) -> None:
        self._send_msg(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID,
                                                     0, 0, mav.MAV_STATE_ACTIVE, 3))

    def run(self) -> FuzzReport:
        """Fuzz for ``duration_s``, then a last probe with the stream stopped."""
        rep = self.report
        self.heartbeat()
        self._t0 = time.time()
        self._last_hb = self._t0          # the wait for the first heartbeat counts as a gap
        self._sample()
        mono = time.monotonic
        start = mono()
        end = start + self.duration_s
        period = 1.0 / self.rate_hz
        next_send = start
        next_sample = start + self.sample_s
        next_hb = start + 1.0
        phase, phase_until = "fuzz", start + self.probe_every_s
        while rep.aborted is None:
            now = mono()
            if now >= end:
                break
            if now >= next_hb:
                self.heartbeat()
                next_hb = now + 1.0
            if now >= next_sample:
                self._sample()
                next_sample = now + self.sample_s
            if phase == "fuzz" and now >= phase_until:
                phase, phase_until = "drain", now + self.drain_s
            elif phase == "drain" and now >= phase_until:
                self._start_probe(time.time())
                phase, phase_until = "probe", now + self.probe_timeout_s
            elif phase == "probe" and (now >= phase_until or self._probe.answered_s is not None):
                phase, phase_until = "fuzz", now + self.probe_every_s
                next_send = now
            if phase == "fuzz":
                if now - next_send > 0.1:
                    next_send = now            # we fell behind: no burst to catch up
                while next_send <= now:
                    d = self.fuzzer.next()
                    self._send(d.data)
                    if d.family == "command":
                        rep.commands_sent += 1
                    rep.history.append(f"{time.time() - self._t0:6.2f} #{d.index} {d.what}")
                    next_send += period
                wait = max(0.0, min(next_send, phase_until, end) - mono())
            else:
                wait = max(0.0, min(phase_until, end) - mono())
            self._recv(min(wait, 0.02))
            self._check_probe(time.time())
        # The stream stopped: one last probe, answered within the probe timeout; the
        # NAMED_VALUE_FLOAT stream back to its default (the fuzz may have turned it off), and
        # one more hdl_err reading if the vehicle sends them.
        if rep.aborted is None:
            deadline = mono() + self.drain_s
            while mono() < deadline:
                self._recv(0.02)
            self._send_msg(mav.MAVLink_command_long_message(
                VEHICLE[0], VEHICLE[1], mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT, 0, 0, 0, 0, 0, 0))
            readings = len(rep.hdl_err)
            self._start_probe(time.time())
            deadline = mono() + self.probe_timeout_s
            while mono() < deadline and (self._probe.answered_s is None
                                         or (rep.hdl_err and len(rep.hdl_err) == readings)):
                self._recv(0.02)
                self._check_probe(time.time())
            if len(rep.hdl_err) > readings:
                rep.hdl_err_final = rep.hdl_err[-1][2]
        self._gap(time.time() - self._last_hb, time.time() - self._t0)   # and the last one
        self._sample(final=True)
        rep.duration_s = time.time() - self._t0
        rep.fuzz_summary = self.fuzzer.summary()
        self.sock.close()
        return rep


def vehicle_param_names() -> list[str]:
    """The parameter ids a default ``auv-autopilot`` lists, in PARAM_REQUEST_LIST order."""
    from autopilot.vehicle.cli import build_core, build_parser
    core = build_core(build_parser().parse_args([]), lambda msg: None, lambda text: None)
    return [spec.name for spec in core.params.specs]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Print a seed's fuzz stream (what the test "
                                             "sends, datagram by datagram).")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--dump", type=int, default=40, metavar="N", help="datagrams to print")
    ap.add_argument("--start", type=int, default=0, metavar="K",
                    help="print from datagram K on (the failure report's #K)")
    ap.add_argument("--params", default=None,
                    help="comma-separated parameter names (default: those a default "
                         "auv-autopilot lists, in its order, as the test fetches them)")
    args = ap.parse_args(argv)
    if args.params is None:
        names = vehicle_param_names()
    else:
        names = [p for p in args.params.split(",") if p]
    fz = MavlinkFuzzer(args.seed, names)
    for _ in range(args.start):
        fz.next()
    for _ in range(args.dump):
        d = fz.next()
        print(f"#{d.index} {d.family:8s} {len(d.data):5d} B  {d.what}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
