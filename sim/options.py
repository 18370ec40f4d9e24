"""Command-line options of the simulated environment, shared by ``auv-experiment`` and
``auv-sim``: the ocean current and the sensor errors (:mod:`sim.truth.current`,
:mod:`sim.truth.sensors`). Everything defaults to off: still water, exact measurements.

Current (earth-fixed; acts through the velocity relative to the water)::

    --current SPEED_M_S DIRECTION_DEG     mean speed and the direction the water flows
                                          towards, degrees clockwise from north
    --current-speed-sigma M_S             Gauss-Markov variation of the speed (stationary
    --current-direction-sigma DEG         standard deviations; 0: constant)
    --current-tau S                       correlation time of both (default 600 s)
    --current-seed N

Sensors (on what the plant emits; white noise per axis, constant bias)::

    --position-sigma M      --position-bias NORTH_M EAST_M   --fix-period S
    --velocity-sigma M_S    --velocity-bias SURGE_M_S SWAY_M_S
    --heading-sigma DEG     --heading-bias DEG
    --yaw-rate-sigma DEG_S  --yaw-rate-bias DEG_S
    --latency-steps K       --sensor-seed N
    --dvl-rate HZ           --ahrs-rate HZ          --fix-latency S
    --dvl-dropout START_S DURATION_S (repeatable)   --dvl-dropout-rate PER_H  --dvl-dropout-s S
    --fix-outlier-share SHARE  --fix-outlier-m M
    --heading-bias-drift DEG   --heading-bias-tau S

``--fix-period S`` gives position fixes every S s of sim time, held in between; ``K``
delays the whole measurement by K samples; ``--fix-latency S`` delivers each fix S s after
its time of validity. Without bottom lock (``--dvl-dropout``, ``--dvl-dropout-rate``) a DVL
sample is invalid, never zero. Bounds are :class:`sim.truth.SensorParams`'s.

Truth model perturbation (truth models only; :func:`sim.truth.scale_truth`)::

    --plant-scale NAME=FACTOR             multiply the coefficient NAME of the truth model's
                                          hydrodynamic section (e.g. N_uudr_kg) by FACTOR;
                                          repeatable, each name at most once
"""

from __future__ import annotations

import argparse
import math

from autopilot.validation import ParameterError
from sim.truth import SCALE_FACTOR_MAX, CurrentParams, PlantScale, SensorParams
from sim.truth.sensors import MAX_DROPOUTS, MAX_LATENCY_S, MAX_OUTLIER_M, MAX_RATE_HZ

_CURRENT_DEFAULTS = CurrentParams()
_SENSOR_DEFAULTS = SensorParams()


def add_environment_args(ap: argparse.ArgumentParser) -> None:
    """Add the current and sensor options (module docstring) to ``ap``."""
    cur = ap.add_argument_group("ocean current (truth models only; default still water)")
    cur.add_argument("--current", type=float, nargs=2, default=None,
                     metavar=("SPEED_M_S", "DIRECTION_DEG"),
                     help="earth-fixed current: speed (m/s) and the direction the water flows "
                          "towards (degrees clockwise from north)")
    cur.add_argument("--current-speed-sigma", type=float, default=0.0, metavar="M_S",
                     help="Gauss-Markov variation of the current speed: stationary standard "
                          "deviation (default 0: constant)")
    cur.add_argument("--current-direction-sigma", type=float, default=0.0, metavar="DEG",
                     help="Gauss-Markov variation of the current direction (default 0)")
    cur.add_argument("--current-tau", type=float, default=_CURRENT_DEFAULTS.speed_tau_s,
                     metavar="S", help="correlation time of speed and direction "
                                       f"(default {_CURRENT_DEFAULTS.speed_tau_s:g} s)")
    cur.add_argument("--current-seed", type=int, default=0, metavar="N",
                     help="seed of the current's variation (default 0)")
    sen = ap.add_argument_group("sensor errors (default: exact measurements)")
    sen.add_argument("--position-sigma", type=float, default=0.0, metavar="M",
                     help="white noise on north and east position (m)")
    sen.add_argument("--position-bias", type=float, nargs=2, default=(0.0, 0.0),
                     metavar=("NORTH_M", "EAST_M"), help="constant position bias (m)")
    sen.add_argument("--fix-period", type=float, default=None, metavar="S",
                     help="position fixes every S s of sim time, held in between "
                          "(default: every sample)")
    sen.add_argument("--velocity-sigma", type=float, default=0.0, metavar="M_S",
                     help="white noise on body surge and sway velocity (m/s)")
    sen.add_argument("--velocity-bias", type=float, nargs=2, default=(0.0, 0.0),
                     metavar=("SURGE_M_S", "SWAY_M_S"), help="constant velocity bias (m/s)")
    sen.add_argument("--heading-sigma", type=float, default=0.0, metavar="DEG",
                     help="white noise on the heading (deg)")
    sen.add_argument("--heading-bias", type=float, default=0.0, metavar="DEG",
                     help="constant heading bias (deg)")
    sen.add_argument("--yaw-rate-sigma", type=float, default=0.0, metavar="DEG_S",
                     help="white noise on the yaw rate (deg/s)")
    sen.add_argument("--yaw-rate-bias", type=float, default=0.0, metavar="DEG_S",
                     help="constant yaw-rate bias (deg/s)")
    sen.add_argument("--latency-steps", type=int, default=0, metavar="K",
                     help="deliver each measurement K samples late (default 0)")
    sen.add_argument("--sensor-seed", type=int, default=0, metavar="N",
                     help="seed of the sensor noise (default 0)")
    _add_timing_args(sen)
    tru = ap.add_argument_group("truth model perturbation (truth models only)")
    tru.add_argument("--plant-scale", type=scale_item, action="append", default=None,
                     metavar="NAME=FACTOR",
                     help="multiply the coefficient NAME of the truth model's hydrodynamic "
                          "section (a field of its YAML, e.g. N_uudr_kg) by FACTOR "
                          f"(in [{1 / SCALE_FACTOR_MAX:g}, {SCALE_FACTOR_MAX:g}]); "
                          "repeatable, each NAME once; unknown names are refused")


def scale_item(text: str) -> tuple[str, float]:
    """``NAME=FACTOR`` -> ``(NAME, FACTOR)`` (argparse type of ``--plant-scale``).

    Raises
    ------
    argparse.ArgumentTypeError
        Not of that form, or FACTOR not a finite number.
    """
    name, sep, value = text.partition("=")
    name = name.strip()
    try:
        factor = float(value)
    except ValueError:
        factor = math.nan
    if not sep or not name.isidentifier() or not math.isfinite(factor):
        raise argparse.ArgumentTypeError(
            f"expected NAME=FACTOR (a coefficient name and a finite number), got {text!r}")
    return name, factor


def plant_scale_from_args(args: argparse.Namespace) -> PlantScale:
    """The ``--plant-scale`` factors in the order given (empty: the truth as shipped)."""
    return tuple(args.plant_scale or ())


def _add_timing_args(sen: argparse._ArgumentGroup) -> None:
    """The sensor rates, fix latency, DVL dropouts, fix outliers and heading drift."""
    sen.add_argument("--dvl-rate", type=float, default=None, metavar="HZ",
                     help=f"DVL samples per second, in (0, {MAX_RATE_HZ:g}] (default: every "
                          "control step)")
    sen.add_argument("--ahrs-rate", type=float, default=None, metavar="HZ",
                     help=f"heading and yaw-rate samples per second, in (0, {MAX_RATE_HZ:g}] "
                          "(default: every control step)")
    sen.add_argument("--fix-latency", type=float, default=0.0, metavar="S",
                     help="each position fix arrives S s after its time of validity, in "
                          f"[0, {MAX_LATENCY_S:g}] (default 0)")
    sen.add_argument("--dvl-dropout", type=float, nargs=2, action="append", default=None,
                     metavar=("START_S", "DURATION_S"),
                     help="no DVL bottom lock from START_S for DURATION_S s of sim time "
                          f"(repeatable, at most {MAX_DROPOUTS}); the samples read invalid")
    sen.add_argument("--dvl-dropout-rate", type=float, default=0.0, metavar="PER_H",
                     help="random losses of bottom lock per hour of sim time, in [0, 3600] "
                          "(Poisson; default 0)")
    sen.add_argument("--dvl-dropout-s", type=float, default=_SENSOR_DEFAULTS.dvl_dropout_s,
                     metavar="S", help="duration of each random loss of bottom lock (s, > 0; "
                                       f"default {_SENSOR_DEFAULTS.dvl_dropout_s:g})")
    sen.add_argument("--fix-outlier-share", type=float, default=0.0, metavar="SHARE",
                     help="share of position fixes that are outliers, in [0, 1] (default 0)")
    sen.add_argument("--fix-outlier-m", type=float, default=_SENSOR_DEFAULTS.fix_outlier_m,
                     metavar="M", help="an outlier's extra error (m, in a random direction; in "
                                       f"[0, {MAX_OUTLIER_M:g}], default "
                                       f"{_SENSOR_DEFAULTS.fix_outlier_m:g})")
    sen.add_argument("--heading-bias-drift", type=float, default=0.0, metavar="DEG",
                     help="slow drift of the heading bias: stationary standard deviation of a "
                          "first-order Gauss-Markov process (deg, in [0, 90]; default 0)")
    sen.add_argument("--heading-bias-tau", type=float,
                     default=_SENSOR_DEFAULTS.heading_bias_tau_s, metavar="S",
                     help="correlation time of that drift (s, > 0; default "
                          f"{_SENSOR_DEFAULTS.heading_bias_tau_s:g})")


def current_from_args(args: argparse.Namespace) -> CurrentParams | None:
    """The current of the options, or None for still water (no option given).

    Raises
    ------
    ParameterError
        A value out of range, named by its option.
    """
    varying = args.current_speed_sigma != 0 or args.current_direction_sigma != 0
    if args.current is None and not varying:
        return None
    speed, direction = args.current if args.current is not None else (0.0, 0.0)
    try:
        return CurrentParams(speed_m_s=speed, direction_deg=direction,
                             speed_sigma_m_s=args.current_speed_sigma,
                             direction_sigma_deg=args.current_direction_sigma,
                             speed_tau_s=args.current_tau, direction_tau_s=args.current_tau,
                             seed=args.current_seed)
    except ParameterError as exc:
        raise ParameterError(f"--current options: {exc}") from None


def sensors_from_args(args: argparse.Namespace) -> SensorParams | None:
    """The sensor errors of the options, or None when all are off (exact measurements).

    Raises
    ------
    ParameterError
        A value out of range, named by its option.
    """
    try:
        p = SensorParams(
            position_sigma_m=args.position_sigma, velocity_sigma_m_s=args.velocity_sigma,
            heading_sigma_deg=args.heading_sigma, yaw_rate_sigma_deg_s=args.yaw_rate_sigma,
            position_bias_north_m=args.position_bias[0],
            position_bias_east_m=args.position_bias[1],
            velocity_bias_surge_m_s=args.velocity_bias[0],
            velocity_bias_sway_m_s=args.velocity_bias[1],
            heading_bias_deg=args.heading_bias, yaw_rate_bias_deg_s=args.yaw_rate_bias,
            position_fix_period_s=args.fix_period, latency_steps=args.latency_steps,
            seed=args.sensor_seed, dvl_rate_hz=args.dvl_rate, ahrs_rate_hz=args.ahrs_rate,
            position_fix_latency_s=args.fix_latency,
            dvl_dropouts=tuple((a, d) for a, d in args.dvl_dropout or ()),
            dvl_dropout_rate_per_h=args.dvl_dropout_rate, dvl_dropout_s=args.dvl_dropout_s,
            fix_outlier_share=args.fix_outlier_share, fix_outlier_m=args.fix_outlier_m,
            heading_bias_drift_deg=args.heading_bias_drift,
            heading_bias_tau_s=args.heading_bias_tau)
    except ParameterError as exc:
        raise ParameterError(f"sensor options: {exc}") from None
    return None if p.exact else p


__all__ = ["add_environment_args", "current_from_args", "plant_scale_from_args", "scale_item",
           "sensors_from_args"]
