"""`auv-autopilot`: the vehicle a ground station sees, flying a sliding-mode law.

    auv-autopilot --scheme tsmc                    # join 127.0.0.1:14550, wait for a mission
    auv-autopilot --scheme ntsmc --reference line --autostart   # the paper's line at once
    auv-autopilot --state-dir ~/.auv-autopilot     # keep parameters and mission
    auv-autopilot --signing-key run.key            # signed MAVLink 2 (docs/signing.md)
    auv-autopilot --navigation ekf                 # fly the navigation filter's estimate

The shell survives any exception raised while one input is handled (a message, a state,
a tick): it prints the traceback on stderr, the core counts it (NAMED_VALUE_FLOAT
``hdl_err``) and says so (STATUSTEXT), and the loop goes on with the next input.
Plans are made in a worker process (:class:`autopilot.vehicle.planning.ProcessPlanner`).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.control.gains import SCHEMES, gains_label, load_gains, resolve_gains
from autopilot.geo import DEFAULT_ORIGIN_DEG
from autopilot.guidance.analytic import REFERENCES, paper_reference
from autopilot.link import fastcodec, ids
from autopilot.link.frame import source as frame_source
from autopilot.link.signing.keys import KeyFileError, load_key, setup_signing_key
from autopilot.link.udp import MavUdp, parse_endpoint
from autopilot.model.vehicle import load_vehicle
from autopilot.navigation import NavParams
from autopilot.navigation.options import add_navigation_args, nav_params_from_args
from autopilot.validation import ParameterError
from autopilot.vehicle.core import AutopilotCore, HilSender
from autopilot.vehicle.dispatch import SENSOR_COMPIDS
from autopilot.vehicle.mission_service import MissionService, warm_up_planner
from autopilot.vehicle.persistence import StateStore, restore
from autopilot.vehicle.planning import Planner, ProcessPlanner
from autopilot.vehicle.settings import GCS_FAILSAFE_ACTIONS, AutopilotSettings


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="auv-autopilot", description=__doc__.split("\n")[1])
    ap.add_argument("--scheme", choices=SCHEMES, default="tsmc", help="control law")
    ap.add_argument("--connect", default="127.0.0.1:14550", metavar="HOST:PORT",
                    help="the sim's UDP port to join (loopback only; default 127.0.0.1:14550)")
    ap.add_argument("--signing-key", type=Path, default=None, metavar="FILE",
                    help="MAVLink 2 signing key file (auv-gcs keygen): sign everything sent, "
                         "accept only messages signed with it (docs/signing.md)")
    ap.add_argument("--vehicle", default="remus100-paper",
                    help="nominal model: vehicle name or YAML path")
    ap.add_argument("--gains", default=None, metavar="YAML",
                    help="gains file (a shipped name or a path; 'paper': the paper's section-5 "
                         "gains; same format as auv-experiment); default: the file the "
                         "--vehicle names, else the paper's")
    ap.add_argument("--rate-hz", type=float, default=200.0, help="control rate (default 200)")
    ap.add_argument("--telem-rate-hz", type=float, default=10.0,
                    help="ground-station telemetry rate (default 10)")
    ap.add_argument("--reference", choices=REFERENCES, default=None,
                    help="AUTO flies the paper's analytic reference instead of a mission")
    ap.add_argument("--autostart", action="store_true",
                    help="arm and enter AUTO at the first vehicle state")
    ap.add_argument("--state-timeout", type=float, default=0.5, metavar="S",
                    help="failsafe when the vehicle state is older than S s (default 0.5)")
    ap.add_argument("--gcs-failsafe", choices=GCS_FAILSAFE_ACTIONS, default="none",
                    help="action when GCS heartbeats stop (default none)")
    ap.add_argument("--gcs-timeout", type=float, default=5.0, metavar="S")
    ap.add_argument("--origin", type=float, nargs=2, default=DEFAULT_ORIGIN_DEG,
                    metavar=("LAT", "LON"), help="geodetic origin of the local frame")
    ap.add_argument("--state-dir", type=Path, default=None, metavar="DIR",
                    help="keep the parameters set and the accepted mission in DIR, restored "
                         "at start (disarmed, STANDBY); see docs/vehicle.md")
    ap.add_argument("--spin-us", type=float, default=200.0, metavar="US",
                    help="in lockstep (states closer than 1 ms apart) busy-poll up to US "
                         "microseconds for the next state before sleeping (default 200; 0 = off)")
    ap.add_argument("--cpu", type=int, default=None, metavar="N",
                    help="pin the process to CPU N (see auv-sim --cpu)")
    ap.add_argument("--timing", action="store_true",
                    help="print control-period statistics (wall clock) at exit")
    ap.add_argument("--quiet", action="store_true", help="no event lines on stderr")
    add_navigation_args(ap)
    return ap


def build_core(args, send, log, send_hil: HilSender | None = None,
               planner: Planner | None = None, store: StateStore | None = None
               ) -> AutopilotCore:
    """Settings, nominal model and mission service from the command line; raises
    ParameterError."""
    vehicle = load_vehicle(args.vehicle)
    gains = resolve_gains(vehicle, args.gains)
    laws = {s: load_gains(s, gains) for s in SCHEMES}
    missions = MissionService.default(vehicle)
    settings = AutopilotSettings(
        scheme=args.scheme, laws=laws, rate_hz=args.rate_hz, telem_rate_hz=args.telem_rate_hz,
        state_timeout_s=args.state_timeout, gcs_failsafe=args.gcs_failsafe,
        gcs_timeout_s=args.gcs_timeout, origin_lat_deg=args.origin[0],
        origin_lon_deg=args.origin[1], guidance=missions.limits, nav_mode=args.navigation,
        navigation=nav_params_from_args(args) or NavParams())
    analytic = paper_reference(args.reference) if args.reference else None
    return AutopilotCore(settings, vehicle, send, missions=missions, analytic=analytic,
                         autostart=args.autostart, log=log, send_hil=send_hil,
                         planner=planner, store=store)


SIM_ACTUATOR_REPORT = (fastcodec.AOS.id, ids.SIM_SYSID)
SIM_TRUTH = (ids.SIM_SYSID, ids.TRUTH_COMPID)


def unread(navigation: str) -> Callable[[bytes], bool]:
    """Which datagrams the vehicle drops unread, by their first frame's header: the sim's
    actuator report (:func:`is_actuator_report`), its ground truth (never the vehicle's
    business) and, flying ``direct``, its sensor messages (used only by ``ekf``)."""
    drop = {SIM_TRUTH}
    if navigation != "ekf":
        drop |= {(ids.SIM_SYSID, c) for c in SENSOR_COMPIDS}

    def skip(data: bytes) -> bool:
        return frame_source(data) in drop or is_actuator_report(data)
    return skip


def is_actuator_report(data: bytes) -> bool:
    """True for a datagram that is, by its header, just the sim's actuator report
    (ACTUATOR_OUTPUT_STATUS from the sim, every few steps on a truth model). It is for
    loggers; the vehicle drops it unread, before a signed link would verify it: nothing in
    it is used, so a forged one changes nothing either."""
    return fastcodec.single_frame_msgid(data) == SIM_ACTUATOR_REPORT


def guarded(core: AutopilotCore, where: str, fn: Callable[..., object], *args) -> bool:
    """``fn(*args)``; an exception is printed with its traceback on stderr, counted and
    reported by the core (:meth:`AutopilotCore.handler_failed`), and not raised. Returns
    whether ``fn`` returned normally."""
    try:
        fn(*args)
        return True
    except Exception as exc:
        print(f"auv-autopilot: exception in {where}:", file=sys.stderr)
        traceback.print_exc(file=sys.stderr)
        try:
            core.handler_failed(where, exc)
        except Exception:                   # reporting must not stop the loop either
            traceback.print_exc(file=sys.stderr)
        return False


def serve_datagram(core: AutopilotCore, decode: Callable[[bytes], list], data: bytes,
                   now: Callable[[], float],
                   handle: Callable[[object, float], None] | None = None) -> bool:
    """One datagram: the sim's state (read with the fast codec) or MAVLink messages
    (``decode``), each handled on its own (by ``handle``, default ``core.handle``; a
    signed link gives :func:`signed_handler`'s), guarded (:func:`guarded`). Returns
    whether it was a state."""
    if handle is None:
        handle = core.handle
    state = fastcodec.decode_state(data, ids.SIM_SYSID, ids.SIM_COMPID)
    if state is not None:
        t_ms, px, py, vx, vy, yaw, yawspeed = state
        if not guarded(core, "state", core.on_state, t_ms, px, py, vx, vy, yaw, yawspeed,
                       now()):
            guarded(core, "state recovery", core.recover_state, t_ms)
        return True
    if is_actuator_report(data):
        return False        # the sim's actuator report, for loggers: not decoded here
    samples = fastcodec.decode_sensors(data, ids.SIM_SYSID)
    if samples is not None:     # the sim's sensor samples (ekf), fast path of the dispatch
        for compid, mtype, values in samples:
            guarded(core, mtype, core.navigation.on_decoded, compid, mtype, values)
        return False
    msgs: list = []
    if not guarded(core, "decode", lambda: msgs.extend(decode(data))):
        return False
    for msg in msgs:
        guarded(core, _msg_name(msg), handle, msg, now())
    return False


def _msg_name(msg) -> str:
    try:
        return str(msg.get_type())
    except Exception:
        return "message"


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if not (0.0 <= args.spin_us <= 1e6):
        print(f"auv-autopilot: error: --spin-us: expected 0..1e6 microseconds, got {args.spin_us}",
              file=sys.stderr)
        return 2
    log = (lambda text: None) if args.quiet else (
        lambda text: print(f"auv-autopilot: {text}", file=sys.stderr, flush=True))
    try:
        host, port = parse_endpoint(args.connect, ids.DEFAULT_PORT)
        key = load_key(args.signing_key) if args.signing_key is not None else None
    except (ValueError, KeyFileError) as exc:
        print(f"auv-autopilot: error: {exc}", file=sys.stderr)
        return 2
    link = MavUdp((host, port), ids.VEHICLE_SYSID, ids.VEHICLE_COMPID, key=key)
    out = FrameBatcher(link)
    mav = link.mav

    # The sim link's signer, for good: SETUP_SIGNING changes only link.signer, the ground
    # stations' (apply_setup_signing), as the sim knows only the start key.
    signer = link.signer

    def send_hil(time_usec: int, controls: Sequence[float], mode: int, flags: int) -> None:
        # Alone and at once (not batched): the sim's lockstep waits for it. Signed (with a
        # key) as it is encoded.
        link.send_raw(fastcodec.encode_hil(mav.seq, ids.VEHICLE_SYSID, ids.VEHICLE_COMPID,
                                           time_usec, controls, mode, flags, signer))
        mav.seq = (mav.seq + 1) % 256
    store = None
    planner = ProcessPlanner(warm_up=warm_up_planner)
    try:
        if args.state_dir is not None:
            store = StateStore(args.state_dir, log=lambda text: print(
                f"auv-autopilot: {text}", file=sys.stderr, flush=True))
        core = build_core(args, out.add, log, send_hil, planner=planner, store=store)
        if store is not None:
            restore(core, store)
    except (ParameterError, OSError) as exc:
        print(f"auv-autopilot: error: {exc}", file=sys.stderr)
        planner.close()
        link.close()
        return 2
    if args.cpu is not None:
        try:
            os.sched_setaffinity(0, {args.cpu})
        except (OSError, AttributeError) as exc:
            log(f"warning: cannot pin to CPU {args.cpu}: {exc}")
    stamps: list[float] = []
    running = True

    def _stop(signum, frame):
        nonlocal running
        running = False
    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    gains = gains_label(resolve_gains(load_vehicle(args.vehicle), args.gains))
    log(f"{args.scheme} on {args.vehicle}, gains {gains}, navigation {args.navigation}: joining "
        f"{host}:{port} from 127.0.0.1:{link.local_port}" + (", signed" if key is not None else ""))
    mono = time.monotonic
    spin_s, spin = args.spin_us * 1e-6, 0.0
    last_state = -1.0
    handle = core.handle if key is None else signed_handler(core, link, log)
    skip = unread(args.navigation)
    next_report = 0.0 if key is not None else float("inf")
    try:
        while running:
            now = mono()
            guarded(core, "tick", core.tick, now)
            if now >= next_report:      # rejected messages: a text at most every 10 s
                next_report = now + 1.0
                report = link.signing_report(now)
                if report is not None:
                    guarded(core, "signing report", core.statustext, report,
                            mavlink2.MAV_SEVERITY_WARNING)
            for data in link.datagrams(timeout=0.02, spin_s=spin, skip=skip):
                if serve_datagram(core, link.decode, data, mono, handle):
                    now = mono()
                    # States closer than 1 ms apart: lockstep (or a fast speed-up), where
                    # the next one follows our command within microseconds; poll for it.
                    spin = spin_s if now - last_state < LOCKSTEP_GAP_S else 0.0
                    last_state = now
                    if args.timing:
                        stamps.append(now)
                guarded(core, "send", out.flush)
            guarded(core, "send", out.flush)
    finally:
        planner.close()
        if store is not None:
            store.close()
        link.close()
    if args.timing:
        print(timing_report(stamps, 1.0 / args.rate_hz), file=sys.stderr, flush=True)
    return 0


LOCKSTEP_GAP_S = 1e-3
SIM_LINK_SYSTEMS = (ids.SIM_SYSID,)
"""Systems whose frames keep the start key after a SETUP_SIGNING: the sim's, which holds
only the key file it started with."""


def signed_handler(core: AutopilotCore, link: MavUdp, log: Callable[[str], None]):
    """``core.handle`` for a signed link (whose messages all verified), with SETUP_SIGNING
    for this vehicle applied (:func:`apply_setup_signing`); the sim's and our own system
    ids never change the key."""
    def handle(msg, wall: float) -> None:
        if msg.get_msgId() == mavlink2.MAVLINK_MSG_ID_SETUP_SIGNING:
            if msg.get_srcSystem() not in (ids.SIM_SYSID, ids.VEHICLE_SYSID) \
                    and msg.target_system in (0, ids.VEHICLE_SYSID) \
                    and msg.target_component in (0, ids.VEHICLE_COMPID):
                apply_setup_signing(core, link, msg, log)
            return
        core.handle(msg, wall)
    return handle


def apply_setup_signing(core: AutopilotCore, link: MavUdp, msg,
                        log: Callable[[str], None]) -> None:
    """Apply a SETUP_SIGNING that verified with the current key (so it comes from a key
    holder): from now on the vehicle signs its ground traffic with the new key and accepts
    only it from every system but the sim's; the sim link (HIL_ACTUATOR_CONTROLS out, the
    sim's state in) keeps the start key, which the sim holds. The vehicle's timestamp is
    raised to ``initial_timestamp``. Refused, with the reason, for what
    :func:`autopilot.link.signing.keys.setup_signing_key` refuses (the all-zero key among
    them). Either way a STATUSTEXT says what happened, signed with the key now in use."""
    source = f"{msg.get_srcSystem()}/{msg.get_srcComponent()}"
    assert link.clock is not None
    try:
        key = setup_signing_key(msg.secret_key, msg.initial_timestamp, link.clock.now())
        link.rekey(key, SIM_LINK_SYSTEMS)
    except ValueError as exc:
        core.statustext(f"SETUP_SIGNING from {source} refused: {exc}",
                        mavlink2.MAV_SEVERITY_WARNING)
        return
    link.clock.observe(msg.initial_timestamp)
    text = (f"signing: new key from {source} for ground stations; the sim link keeps "
            "the start key")
    log(text)
    core.statustext(text, mavlink2.MAV_SEVERITY_NOTICE)


class FrameBatcher:
    """Packs outgoing messages and sends them in as few datagrams as possible.

    Several MAVLink frames per UDP datagram is normal MAVLink-over-UDP (pymavlink, MAVProxy
    and QGroundControl parse every frame of a datagram); it cuts the system calls and the
    sim's relaying work per control step. HIL_ACTUATOR_CONTROLS does not go through here:
    it is sent at once, alone, so the sim's lockstep path sees it without delay.
    """

    MAX_BYTES = 1400

    def __init__(self, link: MavUdp) -> None:
        self.link = link
        self.parts: list[bytes] = []
        self.size = 0

    def add(self, msg) -> None:
        data = msg.pack(self.link.mav)
        self.link.mav.seq = (self.link.mav.seq + 1) % 256
        if self.size + len(data) > self.MAX_BYTES:
            self.flush()
        self.parts.append(data)
        self.size += len(data)

    def flush(self) -> None:
        if self.parts:
            self.link.send_bytes(b"".join(self.parts))
            self.parts.clear()
            self.size = 0


def timing_report(stamps: list[float], period_s: float) -> str:
    """Control-period statistics from the wall-clock times of the control steps."""
    if len(stamps) < 3:
        return "timing: too few control steps"
    periods = sorted(b - a for a, b in zip(stamps, stamps[1:], strict=False))
    jitter = sorted(abs(p - period_s) for p in periods)

    def pct(values, q):
        return values[min(len(values) - 1, int(q * len(values)))]
    return (f"timing: {len(stamps)} steps, period mean {sum(periods) / len(periods) * 1e3:.3f} ms, "
            f"jitter p50 {pct(jitter, 0.5) * 1e3:.3f} ms, p99 {pct(jitter, 0.99) * 1e3:.3f} ms, "
            f"max {jitter[-1] * 1e3:.3f} ms")


if __name__ == "__main__":
    sys.exit(main())
