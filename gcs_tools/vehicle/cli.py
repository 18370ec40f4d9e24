"""`auv-gcs arm | disarm | mode | start | status | param` (see gcs_tools.cli)."""

from __future__ import annotations

import argparse
import math
import time

from gcs_tools.command import CommandError

ENDPOINT_HELP = "the sim's loopback endpoint to join (default 127.0.0.1:14550)"


def add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--udp", default="127.0.0.1:14550", metavar="HOST:PORT", help=ENDPOINT_HELP)
    p.add_argument("--timeout", type=float, default=10.0, metavar="S",
                   help="how long to wait for the vehicle (default 10 s)")


def connect(args):
    """A VehicleLink to the endpoint, after the vehicle's heartbeat was heard."""
    from autopilot.link.udp import parse_endpoint
    from gcs_tools.vehicle.link import VehicleLink
    try:
        host, port = parse_endpoint(args.udp, 14550)
    except ValueError as exc:
        raise CommandError(str(exc)) from None
    link = VehicleLink(port, host, key=getattr(args, "key", None))
    if link.wait_vehicle(args.timeout) is None:
        link.close()
        raise CommandError(f"no vehicle heartbeat on {host}:{port} within {args.timeout:g} s "
                           "(is auv-sim running, and auv-autopilot joined to it? with the "
                           "same --signing-key, if either has one?)")
    return link


def _command(args, cmd: int, *params: float, what: str) -> int:
    from gcs_tools.vehicle.link import result_name
    with connect(args) as link:
        res = link.command(cmd, *params)
        if res == -1:
            raise CommandError(f"{what}: no COMMAND_ACK from the vehicle"
                               + ("" if getattr(args, "key", None) is not None else
                                  " (a vehicle started with --signing-key ignores unsigned "
                                  "commands)"))
        name = result_name("MAV_RESULT", res)
        if res != 0:
            detail = f" ({link.last_status})" if link.last_status else ""
            raise CommandError(f"{what}: vehicle answered {name}{detail}")
        print(f"{what}: {name}")
    return 0


def run_arm(args) -> int:
    from pymavlink.dialects.v20 import common as mav
    return _command(args, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, what="arm")


def run_disarm(args) -> int:
    from pymavlink.dialects.v20 import common as mav
    return _command(args, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0.0, what="disarm")


def run_mode(args) -> int:
    from pymavlink.dialects.v20 import common as mav

    from autopilot.vehicle.modes import Mode
    mode = Mode.from_name(args.name)
    if mode is None:
        raise CommandError(f"mode {args.name!r}: expected one of "
                           f"{[m.name for m in Mode]} (MANUAL = STANDBY, CIRCLE = LOITER)")
    return _command(args, mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                    float(mode), what=f"mode {mode.name}")


def run_start(args) -> int:
    from pymavlink.dialects.v20 import common as mav
    return _command(args, mav.MAV_CMD_MISSION_START, float(args.first), 0.0, what="start")


def mission_words(mc) -> str:
    """MISSION_CURRENT in words: "none" without a mission (total UINT16_MAX or 0, or
    MISSION_STATE_NO_MISSION), else the current item (seq) of the total and the state."""
    from pymavlink.dialects.v20 import common as mav
    state = getattr(mc, "mission_state", 0)
    if mc.total in (0, 0xFFFF) or state == mav.MISSION_STATE_NO_MISSION:
        return "none"
    words = {mav.MISSION_STATE_NOT_STARTED: "not started", mav.MISSION_STATE_ACTIVE: "active",
             mav.MISSION_STATE_PAUSED: "paused", mav.MISSION_STATE_COMPLETE: "complete"}
    text = f"item {mc.seq} of {mc.total}"
    return f"{text}, {words[state]}" if state in words else text


def status_lines(link, window_s: float = 1.5) -> list[str]:
    """Mode, armed, mission item, position and last STATUSTEXT from ``window_s`` of traffic."""
    from autopilot.link import ids
    from autopilot.vehicle.modes import Mode
    latest: dict[str, object] = {}
    deadline = time.monotonic() + window_s
    while time.monotonic() < deadline:
        for m in link.poll(0.05):
            if m.get_srcSystem() == ids.VEHICLE_SYSID:
                latest[m.get_type()] = m
    hb = latest.get("HEARTBEAT")
    lines = []
    if hb is not None:
        mode = Mode.from_custom(hb.custom_mode)
        armed = bool(hb.base_mode & 128)
        lines.append(f"mode      {mode.name if mode else hb.custom_mode}"
                     f" ({'armed' if armed else 'disarmed'})")
    mc = latest.get("MISSION_CURRENT")
    if mc is not None:
        lines.append(f"mission   {mission_words(mc)}")
    lp = latest.get("LOCAL_POSITION_NED")
    att = latest.get("ATTITUDE")
    if lp is not None:
        yaw = f", yaw {math.degrees(att.yaw) % 360:.1f} deg" if att is not None else ""
        lines.append(f"position  N {lp.x:.2f} m, E {lp.y:.2f} m, "
                     f"speed {math.hypot(lp.vx, lp.vy):.2f} m/s{yaw} "
                     f"(sim t = {lp.time_boot_ms / 1000:.2f} s)")
    nav = latest.get("NAV_CONTROLLER_OUTPUT")
    if nav is not None:
        lines.append(f"guidance  {nav.wp_dist} m to target, cross-track {nav.xtrack_error:.3f} m")
    lines.append(f"last text {link.last_status or '-'}")
    return lines


def run_status(args) -> int:
    with connect(args) as link:
        while True:
            print("\n".join(status_lines(link)), flush=True)
            if not args.watch:
                return 0
            print("--", flush=True)


def run_param(args) -> int:
    with connect(args) as link:
        if args.action == "list":
            values = link.param_list(args.timeout)
            if not values:
                raise CommandError("param list: no PARAM_VALUE from the vehicle")
            for name, value in values.items():
                if args.name is None or name.startswith(args.name.upper()):
                    print(f"{name:16s} {value:g}")
            return 0
        if args.name is None:
            raise CommandError(f"param {args.action}: a parameter NAME is required")
        name = args.name.upper()
        if args.action == "get":
            pv = link.param_get(name)
            if pv is None:
                raise CommandError(f"param get {name}: no such parameter (no PARAM_VALUE)")
            print(f"{pv.param_id:16s} {pv.param_value:g}")
            return 0
        if args.value is None:
            raise CommandError(f"param set {name}: a VALUE is required")
        try:
            value = float(args.value)
        except ValueError:
            raise CommandError(f"param set {name}: value {args.value!r} is not a number") from None
        pv = link.param_set(name, value)
        if pv is None:
            raise CommandError(f"param set {name}: no PARAM_VALUE (unknown parameter?)"
                               + (f" ({link.last_status})" if link.last_status else ""))
        if not math.isclose(pv.param_value, value, rel_tol=1e-6, abs_tol=1e-9):
            raise CommandError(f"param set {name}: refused, still {pv.param_value:g}"
                               + (f" ({link.last_status})" if link.last_status else ""))
        print(f"{pv.param_id:16s} {pv.param_value:g}")
        return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add arm, disarm, mode, start, status and param."""
    for name, fn, help_ in (("arm", run_arm, "arm the vehicle"),
                            ("disarm", run_disarm, "disarm the vehicle (zero actuators)")):
        p = sub.add_parser(name, help=help_, description=help_)
        add_common(p)
        p.set_defaults(run=fn)
    p = sub.add_parser("mode", help="switch mode: STANDBY, AUTO, GUIDED, LOITER",
                       description="Switch the vehicle's mode (MAV_CMD_DO_SET_MODE).")
    p.add_argument("name", metavar="NAME", help="STANDBY, AUTO, GUIDED or LOITER")
    add_common(p)
    p.set_defaults(run=run_mode)
    p = sub.add_parser("start", help="start the mission (MAV_CMD_MISSION_START)",
                       description="Start the uploaded mission; the vehicle must be armed.")
    p.add_argument("--first", type=int, default=0, help="first item (default 0)")
    add_common(p)
    p.set_defaults(run=run_start)
    p = sub.add_parser("status", help="mode, armed, mission item, position, last text",
                       description="Print the vehicle's status from its telemetry.")
    p.add_argument("--watch", action="store_true", help="keep printing until Ctrl-C")
    add_common(p)
    p.set_defaults(run=run_status)
    p = sub.add_parser("param", help="param list [PREFIX] | get NAME | set NAME VALUE",
                       description="Read and write the autopilot's parameters.")
    p.add_argument("action", choices=("list", "get", "set"))
    p.add_argument("name", nargs="?", default=None, metavar="NAME")
    p.add_argument("value", nargs="?", default=None, metavar="VALUE")
    add_common(p)
    p.set_defaults(run=run_param)

