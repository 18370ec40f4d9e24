"""`auv-sim`: the simulated REMUS on a MAVLink UDP port.

    auv-sim --udp 14550                      # real time
    auv-sim --udp 14550 --lockstep           # deterministic, as fast as the autopilot
    auv-sim --udp 14550 --lockstep --speedup 4   # the same run, at most 4x real time
    auv-sim --udp 14550 --speedup 10 --disturbance sinusoidal
    auv-sim --udp 14550 --max-peers 8        # relay to at most 8 peers (default 32)
    auv-sim --udp 14550 --lockstep --vehicle remus100-prestero-2001 --current 0.3 90
    auv-sim --udp 14550 --vehicle remus100-prestero-2001 --plant-scale N_uudr_kg=0.8
    auv-sim --udp 14550 --signing-key run.key    # signed MAVLink 2 (docs/signing.md)
    auv-sim --listen 0.0.0.0:14550 --signing-key run.key   # other machines may join

--vehicle picks the plant: a truth model of sim/vehicles first (rudder and propeller,
ocean current, sensor errors: the options of sim/options.py), else a force-input vehicle
(the paper's model; --disturbance). The HEARTBEAT announces which (autopilot/link/hil.py);
commands for the other interface are refused.

The port is a hub (sim/hub.py): at most --max-peers peers (default 32; a new one
evicts the least recently heard, never the vehicle), each limited to --peer-rate
datagrams per second of sim or wall time, whichever is more (default 4000, burst 400:
never reached by an autopilot, lockstep included), relayed in bounded chunks between
physics steps. With --signing-key the sim signs what it sends and integrates only signed
actuator commands; it binds an address other than loopback (--listen) only with a key,
or with --insecure.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
from pathlib import Path

from autopilot.geo import DEFAULT_ORIGIN_DEG
from autopilot.link import ids
from autopilot.link.signing import KeyFileError, load_key
from autopilot.link.udp import listen_policy, parse_listen
from autopilot.validation import ParameterError
from sim.config import SimSettings
from sim.disturbances import DISTURBANCES
from sim.hub import DEFAULT_MAX_PEERS, DEFAULT_PEER_BURST, DEFAULT_PEER_RATE_HZ
from sim.options import (
    add_environment_args,
    current_from_args,
    plant_scale_from_args,
    sensors_from_args,
)
from sim.plants import make_plant
from sim.server import SimServer


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="auv-sim", description=__doc__.split("\n")[0],
                                 epilog=__doc__.split("\n\n", 2)[2],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    where = ap.add_mutually_exclusive_group()
    where.add_argument("--udp", type=int, default=14550, metavar="PORT",
                       help="UDP port on 127.0.0.1 to own and relay (default 14550)")
    where.add_argument("--listen", default=None, metavar="HOST:PORT",
                       help="bind this IPv4 address instead (0.0.0.0: every interface); "
                            "one other than loopback needs --signing-key (or --insecure)")
    ap.add_argument("--signing-key", type=Path, default=None, metavar="FILE",
                    help="MAVLink 2 signing key file (auv-gcs keygen): sign everything sent, "
                         "integrate only signed actuator commands")
    ap.add_argument("--insecure", action="store_true",
                    help="allow --listen on a non-loopback address without a signing key "
                         "(warned about at every start)")
    ap.add_argument("--vehicle", default="remus100-paper",
                    help="the plant: a truth model (remus100-prestero-2001, "
                         "remus100-fossen-2021; sim/vehicles), a force-input vehicle "
                         "(remus100-paper, remus100-prestero) or a YAML path")
    ap.add_argument("--disturbance", choices=DISTURBANCES, default="none",
                    help="the paper's disturbance, eqs. (62)-(64) (force-input plants)")
    ap.add_argument("--actuator-report-steps", type=int, default=4, metavar="K",
                    help="truth models: ACTUATOR_OUTPUT_STATUS (shaft rpm, rudder deg) "
                         "every K steps (default 4)")
    ap.add_argument("--rate-hz", type=float, default=200.0, help="step rate (default 200)")
    ap.add_argument("--substeps", type=int, default=4, help="RK4 steps per sim step")
    ap.add_argument("--lockstep", action="store_true",
                    help="integrate step k only after the command for step k arrived")
    ap.add_argument("--speedup", type=float, default=None, metavar="N",
                    help="run N times faster than real time; with --lockstep: at most N "
                         "times (the same run, slow enough for MAVProxy or QGroundControl)")
    ap.add_argument("--command-timeout", type=float, default=1.0, metavar="S",
                    help="zero the actuators when the last command is S s of sim time old, "
                         "so at --speedup N after S/N s of wall time (lockstep: when a step "
                         "waited S s of wall time for its command) (default 1)")
    ap.add_argument("--max-peers", type=int, default=DEFAULT_MAX_PEERS, metavar="N",
                    help="relay to at most N peers; a new one evicts the least recently "
                         f"heard, never the vehicle (default {DEFAULT_MAX_PEERS})")
    ap.add_argument("--peer-rate", type=float, default=DEFAULT_PEER_RATE_HZ, metavar="HZ",
                    help="per-peer input limit, datagrams per second of sim or wall time, "
                         f"whichever is more (default {DEFAULT_PEER_RATE_HZ:g})")
    ap.add_argument("--peer-burst", type=int, default=DEFAULT_PEER_BURST, metavar="N",
                    help=f"per-peer burst allowance, datagrams (default {DEFAULT_PEER_BURST})")
    ap.add_argument("--origin", type=float, nargs=2, default=DEFAULT_ORIGIN_DEG,
                    metavar=("LAT", "LON"), help="geodetic origin of the local frame")
    ap.add_argument("--initial-yaw-deg", type=float, default=0.0)
    ap.add_argument("--initial-speed", type=float, default=0.0, metavar="M_S",
                    help="surge speed at the start, m/s (default 0: at rest; a truth model's "
                         "shaft starts at the speed that holds it)")
    ap.add_argument("--initial-xy", type=float, nargs=2, default=(0.0, 0.0),
                    metavar=("X_M", "Y_M"))
    ap.add_argument("--position-noise-m", type=float, default=0.0)
    ap.add_argument("--yaw-noise-rad", type=float, default=0.0)
    ap.add_argument("--seed", type=int, default=0, help="seed of the measurement noise")
    ap.add_argument("--duration", type=float, default=None, metavar="S",
                    help="stop after S s of sim time")
    ap.add_argument("--spin-us", type=float, default=200.0, metavar="US",
                    help="lockstep: busy-poll up to US microseconds for each command before "
                         "sleeping (default 200; 0 = always sleep)")
    ap.add_argument("--cpu", type=int, default=None, metavar="N",
                    help="pin the process to CPU N (lockstep runs fastest with sim and "
                         "autopilot on the same CPU)")
    ap.add_argument("--timing", action="store_true",
                    help="at exit, print the real-time steps' lateness and intervals")
    ap.add_argument("--quiet", action="store_true", help="no status lines on stderr")
    add_environment_args(ap)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    # Key and address first: a refusal comes before any socket exists.
    try:
        host, port = (parse_listen(args.listen, ids.DEFAULT_PORT) if args.listen is not None
                      else (ids.LOOPBACK, args.udp))
        key = load_key(args.signing_key) if args.signing_key is not None else None
        warning = listen_policy(host, key is not None, args.insecure)
    except (ValueError, KeyFileError) as exc:
        print(f"auv-sim: error: {exc}", file=sys.stderr)
        return 2
    if warning is not None:
        print(f"auv-sim: {warning}", file=sys.stderr, flush=True)
    clock = "lockstep" if args.lockstep else ("speedup" if args.speedup else "realtime")
    try:
        if args.speedup is not None and not (math.isfinite(args.speedup) and args.speedup > 0):
            raise ParameterError(f"--speedup: expected a positive factor, got {args.speedup:g}")
        settings = SimSettings(
            port=port, rate_hz=args.rate_hz, substeps=args.substeps, clock=clock,
            speedup=args.speedup if clock == "speedup" else 1.0,
            max_speedup=args.speedup if clock == "lockstep" else None,
            command_timeout_s=args.command_timeout, max_peers=args.max_peers,
            peer_rate_hz=args.peer_rate, peer_burst=args.peer_burst,
            origin_lat_deg=args.origin[0], origin_lon_deg=args.origin[1],
            initial_x_m=args.initial_xy[0], initial_y_m=args.initial_xy[1],
            initial_yaw_deg=args.initial_yaw_deg, initial_speed_m_s=args.initial_speed,
            position_noise_m=args.position_noise_m,
            yaw_noise_rad=args.yaw_noise_rad, seed=args.seed, duration_s=args.duration,
            spin_us=args.spin_us, actuator_report_steps=args.actuator_report_steps)
        plant = make_plant(args.vehicle, current_from_args(args), args.disturbance,
                           plant_scale_from_args(args))
        sensors = sensors_from_args(args)
        if sensors is not None and (args.position_noise_m > 0 or args.yaw_noise_rad > 0):
            raise ParameterError("sensor errors: give either --position-noise-m/--yaw-noise-rad "
                                 "or the sensor model's options, not both")
    except ParameterError as exc:
        print(f"auv-sim: error: {exc}", file=sys.stderr)
        return 2
    log = (lambda text: None) if args.quiet else (lambda text: print(text, file=sys.stderr,
                                                                       flush=True))
    try:
        server = SimServer(settings, plant, log=log, timing=args.timing, sensors=sensors,
                           key=key, host=host, insecure=args.insecure)
    except OSError as exc:
        print(f"auv-sim: error: cannot bind {host}:{port}: {exc.strerror}", file=sys.stderr)
        return 2

    if args.cpu is not None:
        try:
            os.sched_setaffinity(0, {args.cpu})
        except (OSError, AttributeError) as exc:
            print(f"auv-sim: warning: cannot pin to CPU {args.cpu}: {exc}", file=sys.stderr)

    def _stop(signum, frame):
        server.stop()
    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    try:
        stats = server.run()
    finally:
        server.close()
    log(f"auv-sim: stopped at t = {server.t:.3f} s after {stats.steps} steps, "
        f"{stats.commands} commands, {stats.rx_datagrams} datagrams received")
    log(f"auv-sim: hub: {stats.relayed} relayed sends, {stats.rate_limited} rate-limited, "
        f"{stats.relay_dropped} dropped from the relay queue, {stats.evicted} peers evicted, "
        f"{stats.refused} refused, at most {stats.max_peers_seen} peers")
    if args.timing:
        print(server.timing_report(), file=sys.stderr, flush=True)
    if server.lockstep_wall is not None and server.lockstep_steps:
        wall = server.lockstep_wall
        log(f"auv-sim: lockstep {server.lockstep_steps} steps in {wall:.3f} s wall: "
            f"{server.lockstep_steps / wall:.0f} steps/s, "
            f"{server.lockstep_steps * server.dt / wall:.1f}x real time")
    return 0


if __name__ == "__main__":
    sys.exit(main())
