"""Analysis time of a one-hour lockstep log (``auv-gcs analyze``, target < 30 s).

The log is generated once and cached (``out/bench/analyze_<duration>s_<telemetry>.mcap``,
not in git; the processes' logs beside it in ``analyze_<duration>s_<telemetry>.logs/``):
``auv-sim --lockstep --duration 3600``, ``auv-gcs log`` and ``auv-autopilot`` on a free
loopback port, a ground station reading the parameters, uploading seven lawnmower survey
loops (84 waypoints, 3555 s planned; the reference then loiters to the end of the hour),
arming and starting. Then :func:`gcs_tools.analysis.analyze_file` is timed (best of
``--repeat``) with its reading stage apart, and, with ``--compare-readers``, reading the
same channels with mcap's own reader (``iter_messages(topics=...)``) for comparison.

Examples::

    python benchmarks/bench_analyze.py                          # default 10 Hz telemetry
    python benchmarks/bench_analyze.py --telemetry streams200   # reference, S1/S2 at 200 Hz
    python benchmarks/bench_analyze.py --telemetry telem200 --compare-readers
    python benchmarks/bench_analyze.py --regenerate --duration 600

``--telemetry``: ``telem10`` (auv-autopilot defaults), ``streams200`` (SET_MESSAGE_INTERVAL
of POSITION_TARGET_LOCAL_NED and NAMED_VALUE_FLOAT at every control step), ``telem200``
(``TELEM_RATE_HZ`` 200, i.e. ``--telem-rate-hz 200``, set after the upload: every stream at
every step).
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from gcs_tools.processes import free_udp_port, started  # noqa: E402

CACHE = ROOT / "out" / "bench"
SURVEY = [(80, 0), (80, 20), (0, 20), (0, 40), (80, 40), (80, 60), (0, 60), (0, 80),
          (80, 80), (80, 100), (0, 100)]
LOOPS = 7
STEP_S = 0.005


def write_mission(path: Path, loops: int = LOOPS) -> Path:
    """``loops`` survey loops, each back to the origin (12 waypoints a loop)."""
    items = []
    for _ in range(loops):
        items += [{"waypoint": {"north_m": float(n), "east_m": float(e)}} for n, e in SURVEY]
        items.append({"waypoint": {"north_m": 0.0, "east_m": 0.0}})
    path.write_text(yaml.safe_dump({"name": f"survey_x{loops}",
                                    "description": f"{loops} survey loops", "items": items}))
    return path


def generate(out: Path, telemetry: str, duration_s: float) -> None:
    """Fly the long mission in the lockstep SITL with the logger; write ``out`` (the
    processes' logs in ``<out>.logs/``)."""
    from pymavlink.dialects.v20 import common as mav

    from gcs_tools.mission.client import upload_blocking
    from gcs_tools.mission.files import load_items
    from gcs_tools.vehicle.link import VehicleLink

    out.parent.mkdir(parents=True, exist_ok=True)
    part = out.with_suffix(".part.mcap")      # renamed to ``out`` once complete
    part.unlink(missing_ok=True)
    mission = write_mission(out.with_suffix(".mission.yaml"))
    port = free_udp_port()
    log_dir = out.with_suffix(".logs")
    log_dir.mkdir(exist_ok=True)
    specs = [
        ("sim.cli", ["--udp", str(port), "--lockstep", "--duration", str(duration_s)]),
        ("gcs_tools.cli", ["log", "--out", str(part), "--udp", f"127.0.0.1:{port}",
                           "--force", "--quiet"]),
        ("autopilot.vehicle.cli", ["--connect", f"127.0.0.1:{port}", "--scheme", "tsmc",
                                   "--quiet"]),
    ]
    t0 = time.monotonic()
    # cwd: the children import this tree's packages, as this script does
    with started(*specs, log_dir=log_dir, settle_s=0.4, cwd=ROOT) as (sim, logger, _):
        with VehicleLink(port) as gcs:
            if gcs.wait_vehicle(10) is None:
                raise RuntimeError("the autopilot did not show up")
            gcs.param_list(5.0)
            result = upload_blocking(gcs.link, load_items(mission), timeout_s=60)
            if not result.ok:
                raise RuntimeError(f"upload failed: {result.message}")
            # after the upload: 200 Hz streams would flood this ground station
            if telemetry == "telem200":     # the same as auv-autopilot --telem-rate-hz 200
                gcs.param_set("TELEM_RATE_HZ", 200.0)
            if telemetry == "streams200":
                for msgid in (mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED,
                              mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT):
                    gcs.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, msgid, STEP_S * 1e6)
            if gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) != mav.MAV_RESULT_ACCEPTED or \
                    gcs.command(mav.MAV_CMD_MISSION_START, 0, 0) != mav.MAV_RESULT_ACCEPTED:
                raise RuntimeError("arming or starting refused")
        print(f"generating {out.name}: {duration_s:g} s of sim time in lockstep ...",
              file=sys.stderr)
        while sim.alive():
            time.sleep(1.0)
        if logger.stop(signal.SIGINT, timeout=60) != 0:
            raise RuntimeError(f"the logger failed (see {logger.log_path})")
        part.rename(out)
        print(f"generated in {time.monotonic() - t0:.0f} s wall", file=sys.stderr)
    print(logger.output().strip(), file=sys.stderr)


def file_messages(path: Path) -> int:
    from mcap.reader import make_reader
    with open(path, "rb") as f:
        s = make_reader(f).get_summary()
    return s.statistics.message_count if s is not None and s.statistics else 0


def bench(path: Path, repeat: int, compare: bool) -> None:
    from gcs_tools.analysis import analyze_file, decode_filters, read_channels

    n_file = file_messages(path)
    size = path.stat().st_size
    t_read = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        channels, _ = read_channels(path, filters=decode_filters)
        t_read = min(t_read, time.perf_counter() - t)
    n_read = sum(len(c.messages) for c in channels.values())
    best = float("inf")
    result = None
    for _ in range(repeat):
        t = time.perf_counter()
        result = analyze_file(path)
        best = min(best, time.perf_counter() - t)
    s = result.summary
    print(f"{path.name}: {size / 2**20:.1f} MiB, {n_file} messages, sim "
          f"{s['start_sim_s']:.1f}..{s['end_sim_s']:.1f} s, {s['state_samples']} states, "
          f"reference {s['reference_rate_hz']:.0f} Hz, {len(s['items'])} items "
          f"({sum(it['reached'] for it in s['items'])} reached)")
    print(f"analyze_file: {best:.2f} s (best of {repeat}) = {n_file / best:,.0f} file "
          f"messages/s; {n_read} messages of {len(channels)} channels decoded "
          f"({n_read / best:,.0f} /s)")
    print(f"  of which reading + JSON decoding: {t_read:.2f} s (best of {repeat}), analysis: "
          f"{best - t_read:.2f} s")
    print(f"  tracking RMS {s['tracking_rms_m']:.3g} m, cross-track RMS "
          f"{s['cross_track_rms_m']:.3g} m, mission time {s['mission_time_flown_s']} s, "
          f"warnings: {s['warnings']}")
    if compare:
        import json

        from mcap.reader import make_reader
        topics = sorted(channels)
        t = time.perf_counter()
        with open(path, "rb") as f:
            n = sum(1 for _ in make_reader(f).iter_messages(topics=topics))
        t_mcap = time.perf_counter() - t
        print(f"mcap iter_messages(topics=...) of the same {len(topics)} channels: "
              f"{t_mcap:.2f} s for {n} messages (no JSON decoding)")
        t = time.perf_counter()
        with open(path, "rb") as f:
            msgs = [json.loads(m.data) for _, _, m in make_reader(f).iter_messages(
                topics=topics, log_time_order=False)]
        print(f"  ... plus json.loads per message: {time.perf_counter() - t:.2f} s "
              f"({len(msgs)} messages)")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--telemetry", choices=("telem10", "streams200", "telem200"),
                    default="telem10")
    ap.add_argument("--duration", type=float, default=3600.0, metavar="S",
                    help="sim time of the generated log (default 3600)")
    ap.add_argument("--file", type=Path, default=None,
                    help="analyse this MCAP instead of the cached/generated one")
    ap.add_argument("--regenerate", action="store_true")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--compare-readers", action="store_true",
                    help="also time mcap's own reader on the same channels")
    args = ap.parse_args(argv)
    path = args.file
    if path is None:
        path = CACHE / f"analyze_{args.duration:g}s_{args.telemetry}.mcap"
        if args.regenerate or not path.is_file():
            generate(path, args.telemetry, args.duration)
    bench(path, args.repeat, args.compare_readers)
    return 0


if __name__ == "__main__":
    sys.exit(main())
