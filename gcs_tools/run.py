"""`auv-run`: the whole loop in one command.

    auv-run                                   # survey mission, TSMC, FTSMC and NTSMC
    auv-run missions/square.yaml --scheme ntsmc,smc --out out/square
    auv-run --live --pace 10                  # watch it in Foxglove at 10x real time
    auv-run square --vehicle remus100-prestero-2001 --scheme tsmc --navigation ekf \
        --position-sigma 0.5 --fix-period 1 --velocity-sigma 0.01   # sensors and the filter

For each scheme: start auv-sim (lockstep), auv-autopilot (with a temporary state
directory of its own) and the MCAP logger on a free loopback port; upload the mission, arm,
start; show progress until the mission's last item is reached, then one loiter lap; stop
everything (also on Ctrl-C: no process is left behind); then analyse the logs, print one
comparison table and say where the MCAP files and plots are. The current, sensor and
plant options of ``auv-sim`` (:mod:`sim.options`) go to the sim, ``--navigation`` and
``--nav-params`` to the autopilot; with sensor errors on, tracking is on the sim's truth and
the navigation error (the vehicle's reported position minus the truth) is printed per run
(:mod:`gcs_tools.analysis.navigation`).

Every run is signed (MAVLink 2 signing, docs/signing.md): a fresh key per scheme, written
mode 0600 to ``OUT/logs/<mission>-<scheme>.key`` and removed when the run ends, or the
key of ``--signing-key FILE`` (to join the runs with a ground station of your own).
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import signal
import sys
import tempfile
import time
from pathlib import Path

from autopilot.control.gains import SCHEMES, TERMINAL_SCHEMES
from autopilot.navigation.options import add_navigation_args
from gcs_tools.processes import Child, free_udp_port, module_cmd, start
from sim.options import add_environment_args

DEFAULT_MISSION = "survey"


class RunError(Exception):
    """A run could not be completed; the message says which step and why."""


def forwarded(actions: list[argparse.Action], args: argparse.Namespace) -> tuple[str, ...]:
    """The command-line words of the options among ``actions`` given other than their
    default (repeated options once per value, pairs as two words): to pass them on."""
    out: list[str] = []
    for a in actions:
        value = getattr(args, a.dest)
        if not a.option_strings or value == a.default:
            continue
        values = value if isinstance(a, argparse._AppendAction) else [value]
        for v in values:
            if a.dest == "plant_scale":          # (NAME, FACTOR) back to NAME=FACTOR
                words = [f"{v[0]}={v[1]!r}"]
            else:
                words = [str(w) for w in v] if isinstance(v, (list, tuple)) else [str(v)]
            out += [a.option_strings[0], *words]
    return tuple(out)


def _start(name: str, args: list[str], log_dir: Path) -> Child:
    """``python -m ARGS`` as ``name``, output in ``log_dir/<name>.log``, in its own process
    group: a Ctrl-C in the terminal reaches auv-run, which stops the children in order (the
    logger must finish its file before the sim goes away)."""
    return start(name, module_cmd(*args), log_dir / f"{name}.log", new_session=True)


def _progress_line(text: str, tty: bool) -> None:
    if tty:
        sys.stderr.write("\r" + text.ljust(100)[:100])
    else:
        sys.stderr.write(text + "\n")
    sys.stderr.flush()


def _announce_live(live: Child, timeout_s: float = 10.0) -> None:
    """Wait for ``auv-gcs live`` to listen and say where (its first line names the URL)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        text = live.tail(5)
        if "ws://" in text:
            url = text[text.index("ws://"):].split()[0]
            print(f"live: {url} (Foxglove / Lichtblick: Open connection, Foxglove WebSocket)",
                  file=sys.stderr, flush=True)
            return
        if live.proc.poll() is not None:
            raise RunError(f"auv-gcs live exited ({live.proc.returncode}):\n" + live.tail())
        time.sleep(0.05)
    raise RunError("auv-gcs live did not start listening:\n" + live.tail())


def fly_one(mission_path: Path, scheme: str, out_dir: Path, vehicle: str, loiter_laps: float,
            timeout_s: float, pin: bool, pace: float | None = None,
            live_port: int | None = None, key_file: Path | None = None,
            gains: str | None = None, sim_extra: tuple[str, ...] = (),
            autopilot_extra: tuple[str, ...] = ()) -> Path:
    """Fly ``mission_path`` with ``scheme`` in lockstep (at most ``pace`` x real time if
    given); returns the MCAP file. With ``live_port`` an ``auv-gcs live`` serves the run on
    ws://127.0.0.1:<live_port> (0: a free port, printed). Every process signs with the key
    in ``key_file``, or without one with a fresh key written for this run (mode 0600, in
    the logs directory) and removed at its end. ``gains``: the autopilot's ``--gains``
    (None: the vehicle's own gains file, else the paper's); ``sim_extra``,
    ``autopilot_extra``: more options for the sim and the autopilot."""
    from pymavlink.dialects.v20 import common as mav

    from autopilot.link import ids
    from autopilot.link.signing.keys import load_key
    from gcs_tools.mission.client import upload_blocking
    from gcs_tools.mission.files import load_items
    from gcs_tools.signing.keys import new_key, write_key
    from gcs_tools.vehicle.link import VehicleLink, result_name

    items = load_items(mission_path, vehicle)
    port = free_udp_port()
    stem = f"{mission_path.stem}-{scheme}"
    mcap = out_dir / f"{stem}.mcap"
    log_dir = out_dir / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    fresh_key = key_file is None
    if key_file is None:
        key_file = write_key(log_dir / f"{stem}.key", new_key(), overwrite=True)
    signing = ["--signing-key", str(key_file)]
    cpu = ["--cpu", "0"] if pin and (os.cpu_count() or 1) >= 2 else []
    children: list[Child] = []
    tty = sys.stderr.isatty()
    # A state directory of its own, removed after the run: each run starts from the
    # command line's parameters and no mission (a state dir is where they would persist).
    state_dir = Path(tempfile.mkdtemp(prefix=f"auv-run-{stem}-state-"))
    try:
        key = load_key(key_file)
        paced = ["--speedup", f"{pace:g}"] if pace else []
        children.append(_start(f"{stem}-sim", ["sim.cli", "--udp", str(port), "--lockstep",
                                               *paced, "--vehicle", vehicle, "--quiet", *cpu,
                                               *signing, *sim_extra], log_dir))
        time.sleep(0.2)
        children.append(_start(f"{stem}-logger", ["gcs_tools.cli", "log", "--out", str(mcap),
                                                  "--udp", f"127.0.0.1:{port}", "--force",
                                                  "--quiet", *signing], log_dir))
        if live_port is not None:
            live = _start(f"{stem}-live", ["gcs_tools.cli", "live", "--udp",
                                           f"127.0.0.1:{port}", "--ws-port", str(live_port),
                                           "--quiet", *signing], log_dir)
            children.append(live)
            _announce_live(live)
        time.sleep(0.3)
        # skips the lockstep loop's datagrams; the logger has them
        link = VehicleLink(port, key=key)
        try:
            children.append(_start(f"{stem}-autopilot",
                                   ["autopilot.vehicle.cli", "--connect", f"127.0.0.1:{port}",
                                    "--scheme", scheme, "--vehicle", vehicle, "--quiet",
                                    "--state-dir", str(state_dir), *cpu, *signing,
                                    *(["--gains", gains] if gains is not None else []),
                                    *autopilot_extra],
                                   log_dir))
            if link.wait_vehicle(15) is None:
                raise RunError(f"{scheme}: the autopilot did not come up:\n"
                               + children[-1].tail())
            result = upload_blocking(link.link, items, timeout_s=30)
            if not result.ok:
                raise RunError(f"{scheme}: upload of {mission_path} refused: {result.message}")
            for cmd, params, what in ((mav.MAV_CMD_COMPONENT_ARM_DISARM, (1.0,), "arm"),
                                      (mav.MAV_CMD_MISSION_START, (), "start")):
                res = link.command(cmd, *params)
                if res != mav.MAV_RESULT_ACCEPTED:
                    raise RunError(f"{scheme}: {what}: {result_name('MAV_RESULT', res)} "
                                   f"({link.last_status})")
            # Read into the log what the analysis needs (law, boundary layer) and the lap.
            link.param_get("CTRL_SCHEME")
            link.param_get(f"{scheme.upper()}_PHI")
            radius = link.param_get("LOIT_RADIUS_M")
            cruise = link.param_get("GUID_CRUISE")
            lap_s = (2 * math.pi * radius.param_value / cruise.param_value
                     if radius is not None and cruise is not None else 90.0)
            n = len(items)
            reached: set[int] = set()
            t_sim = t_start = t_done = None
            x = y = 0.0
            deadline = time.monotonic() + timeout_s
            last_print = 0.0
            while True:
                for m in link.poll(0.05):
                    kind, src = m.get_type(), m.get_srcSystem()
                    if kind == "LOCAL_POSITION_NED" and src == ids.VEHICLE_SYSID:
                        t_sim, x, y = m.time_boot_ms / 1000.0, m.x, m.y
                        if t_start is None:
                            t_start = t_sim
                    elif src == ids.VEHICLE_SYSID and kind == "MISSION_ITEM_REACHED":
                        reached.add(m.seq)
                    elif src == ids.VEHICLE_SYSID and kind == "STATUSTEXT" \
                            and "mission complete" in m.text and t_done is None:
                        t_done = t_sim
                if t_done is None and len(reached) >= n:
                    t_done = t_sim
                now = time.monotonic()
                if now - last_print > (0.25 if tty else 2.0) and t_sim is not None:
                    last_print = now
                    phase = "loiter lap" if t_done is not None else "mission"
                    _progress_line(f"{scheme:6s} {phase:10s} items {len(reached):3d}/{n}  "
                                   f"sim t {t_sim - (t_start or 0):7.1f} s  "
                                   f"N {x:7.1f} m  E {y:7.1f} m", tty)
                if t_done is not None and t_sim is not None and \
                        t_sim >= t_done + loiter_laps * lap_s:
                    break
                if now > deadline:
                    raise RunError(f"{scheme}: mission not finished after {timeout_s:g} s wall "
                                   f"({len(reached)}/{n} items)")
                for c in children:
                    if c.proc.poll() is not None:
                        raise RunError(f"{scheme}: {c.name} exited ({c.proc.returncode}):\n"
                                       + c.tail())
            if tty:
                sys.stderr.write("\n")
            link.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0.0)
        finally:
            link.close()
    finally:
        # Logger first, with SIGINT, so it finishes the MCAP file (summary, indexes).
        for c in sorted(children, key=lambda c: 0 if c.name.endswith("logger") else 1):
            c.stop(signal.SIGINT if c.name.endswith("logger") else signal.SIGTERM)
        shutil.rmtree(state_dir, ignore_errors=True)
        if fresh_key:
            key_file.unlink(missing_ok=True)
    return mcap


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="auv-run", description=__doc__.split("\n")[0],
                                 epilog="Example: auv-run missions/square.yaml --scheme "
                                        "tsmc,smc")
    ap.add_argument("mission", nargs="?", default=DEFAULT_MISSION,
                    help="mission YAML/.plan/.waypoints file or shipped name (default survey)")
    ap.add_argument("--scheme", default=",".join(TERMINAL_SCHEMES),
                    help="comma-separated laws (default tsmc,ftsmc,ntsmc)")
    ap.add_argument("--vehicle", default="remus100-paper", help="vehicle name or YAML path")
    ap.add_argument("--gains", default=None, metavar="YAML",
                    help="the autopilot's gains file (a shipped name or a path; 'paper': the "
                         "paper's section-5 gains); default: the file the vehicle names, else "
                         "the paper's")
    ap.add_argument("--out", type=Path, default=Path("out/run"),
                    help="directory for MCAP files, plots and logs (default out/run)")
    ap.add_argument("--loiter-laps", type=float, default=1.0,
                    help="laps of the final loiter to fly after the last item (default 1)")
    ap.add_argument("--timeout", type=float, default=600.0, metavar="S",
                    help="wall-clock limit per scheme (default 600 s)")
    ap.add_argument("--no-pin", action="store_true",
                    help="do not pin sim and autopilot to one CPU")
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--pace", type=float, default=None, metavar="N",
                    help="run the lockstep at most N times real time (the same runs; to "
                         "watch them, with --live)")
    ap.add_argument("--live", type=int, nargs="?", const=8765, default=None, metavar="PORT",
                    help="serve each run live to Foxglove / Lichtblick on "
                         "ws://127.0.0.1:PORT (default 8765; 0 = a free port per run)")
    ap.add_argument("--signing-key", type=Path, default=None, metavar="FILE",
                    help="sign every run with this key file (auv-gcs keygen) instead of a "
                         "fresh key per run, so your own ground station can join")
    env_start = len(ap._actions)
    add_environment_args(ap)
    env_actions = ap._actions[env_start:]
    add_navigation_args(ap)
    nav_actions = ap._actions[env_start + len(env_actions):]
    args = ap.parse_args(argv)
    sim_extra, autopilot_extra = forwarded(env_actions, args), forwarded(nav_actions, args)
    if args.pace is not None and not (math.isfinite(args.pace) and args.pace > 0):
        print(f"auv-run: error: --pace: expected a positive factor, got {args.pace:g}",
              file=sys.stderr)
        return 2
    if args.live is not None and not 0 <= args.live < 65536:
        print(f"auv-run: error: --live: expected a port in 0..65535, got {args.live}",
              file=sys.stderr)
        return 2
    schemes = [s.strip() for s in args.scheme.split(",") if s.strip()]
    bad = [s for s in schemes if s not in SCHEMES]
    if bad or not schemes:
        print(f"auv-run: error: --scheme: expected a comma-separated list of {list(SCHEMES)}, "
              f"got {args.scheme!r}", file=sys.stderr)
        return 2
    from autopilot.control.gains import gains_label, resolve_gains
    from autopilot.link.signing.keys import KeyFileError, load_key
    from autopilot.model.vehicle import load_vehicle
    from autopilot.validation import ParameterError
    from experiments.mission_run import resolve_mission_path
    try:
        mission_path = resolve_mission_path(args.mission)
        if args.signing_key is not None:
            load_key(args.signing_key)        # refused now, not in the first child
        gains = gains_label(resolve_gains(load_vehicle(args.vehicle), args.gains))
    except (ParameterError, KeyFileError) as exc:
        print(f"auv-run: error: {exc}", file=sys.stderr)
        return 2
    print(f"auv-run: {mission_path.name} on {args.vehicle} with {', '.join(schemes)}, gains "
          f"{gains}", file=sys.stderr, flush=True)
    args.out.mkdir(parents=True, exist_ok=True)

    def _terminate(signum, frame):
        raise KeyboardInterrupt   # same clean stop as Ctrl-C
    signal.signal(signal.SIGTERM, _terminate)
    t0 = time.monotonic()
    files: list[Path] = []
    try:
        for scheme in schemes:
            files.append(fly_one(mission_path, scheme, args.out, args.vehicle, args.loiter_laps,
                                 args.timeout, not args.no_pin, pace=args.pace,
                                 live_port=args.live, key_file=args.signing_key,
                                 gains=args.gains, sim_extra=sim_extra,
                                 autopilot_extra=autopilot_extra))
    except KeyboardInterrupt:
        print("\nauv-run: interrupted; every process was stopped", file=sys.stderr)
        return 130
    except (RunError, ParameterError, KeyFileError, OSError) as exc:
        print(f"\nauv-run: error: {exc}", file=sys.stderr)
        return 1
    flown = time.monotonic() - t0
    from gcs_tools.analysis import (
        AnalysisError,
        analyze_file,
        comparison_table,
        write_plots,
    )
    try:
        # end='auto': the window ends when the vehicle leaves armed AUTO (auv-run disarms
        # before the logger stops; the zero-control tail is not part of the mission).
        results = [analyze_file(f, vehicle=args.vehicle, end="auto") for f in files]
    except AnalysisError as exc:
        print(f"auv-run: error: analysis: {exc}", file=sys.stderr)
        return 1
    print(comparison_table(results))
    for r in results:
        s = r.summary
        if s.get("navigation_error_rms_m") is not None:
            print(f"{r.label}: tracking on the {s['state_source']}; navigation error "
                  f"(reported position - truth) RMS {s['navigation_error_rms_m']:.3f} m, max "
                  f"{s['navigation_error_max_m']:.3f} m over {s['navigation_error_samples']} "
                  "reports")
    print(f"\nflew {mission_path.name} with {', '.join(schemes)} in {flown:.1f} s wall")
    print("MCAP files:  " + "  ".join(str(f) for f in files))
    if not args.no_plots:
        plots = write_plots(results, args.out / "plots")
        print(f"plots:       {args.out / 'plots'} ({len(plots)} PNG files)")
    print("analyse again or compare: auv-gcs analyze " + " ".join(str(f) for f in files))
    print("open the MCAP files in Foxglove or Lichtblick (see README)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
