"""The autopilot's settings as MAVLink parameters (parameter microservice).

Every parameter is sent as MAV_PARAM_TYPE_REAL32; integer-valued parameters (the exponents
p and q, CTRL_SCHEME, FS_GCS_ACTION) must be set to integral values. Every parameter has a
documented range (:class:`ParamSpec`: ``lo``, ``hi``, ``unit`` and why), checked first; a
set then builds new settings through the validating dataclasses, so a value that breaks
the laws' derivation (an even exponent, q >= p) or the checks across fields
(:class:`autopilot.vehicle.settings.AutopilotSettings`: the boundary-layer step
W / (phi f) <= 1) is refused too, and the unchanged value echoed.

Why the ranges (the paper plant: m - X_udot = 31.4 kg, Iz - N_rdot = 39 kg m^2; the REMUS
100: 22 N of thrust, 2.5 m/s):

- switching gains W1, W2: the reaching rates of S1, S2 (S' = -W sat(S/phi), eqs. (24)-(25));
  W1 (m - X_udot) is the surge force the switching term asks for, so W1 = 5 m/s^2 is 160 N,
  seven times the thrust; W2 likewise a yaw moment (about 250 N m at 5); TSMC_W1 = 1e6
  flew 37 m off the reference at 4.5 m/s.
- boundary layer phi: 1e-3 .. 1 in the units of S; |S(0)| is about 0.75 on the paper's
  runs, a layer of 1 is no sliding mode. With the control rate f, W dt / phi <= 1 (the
  settings' cross-check): inside the layer the sampled S_(k+1) = (1 - W dt/phi) S_k must
  not change sign in one step (exact for TSMC, FTSMC, SMC; NTSMC's rate is scaled by
  c (p/q) |e|^(p/q - 1), below 1 for the errors flown).
- surface coefficients (beta, alpha, c, lambda): 0.01 .. 10, two decades either side of the
  paper's 0.3 .. 1.5; beyond, one term of the surface is all of it.
- exponents q, p: odd integers 1 .. 31 (real odd roots), q < p; larger pairs give no ratio
  a smaller pair does not give within 2 %.
- failsafes: FS_STATE_TMO 0.05 .. 10 s (10 states at 200 Hz, so a loaded machine does not
  trip it; 10 s is 25 m without control at 2.5 m/s, longer turns the failsafe off in
  effect); FS_GCS_TMO 2 .. 600 s (two 1 Hz heartbeats; ten minutes).
- guidance (GUID_*, LOIT_RADIUS_M): the guidance's own ranges
  (:data:`autopilot.guidance.limits.LIMIT_RANGES`), which keep every plan within the
  planner's budget;
- the rest: see each parameter's ``why`` (docs/parameters.md lists them).

Naming: ``<SCHEME>_<FIELD>`` for law gains (TSMC_W1, FTSMC_ALPHA1, NTSMC_C2, SMC_LAMBDA1,
...), ``KIN_*`` desired-velocity gains and ``GRD_*`` guards (shared by all laws),
``CTRL_*`` control, ``FS_*`` failsafes, ``FB_*`` fallback law, ``GUID_*`` / ``LOIT_*``
guidance, ``NAV_*`` the navigation filter (used with ``--navigation ekf``; ranges are
:class:`autopilot.navigation.NavParams`'s).
"""

from __future__ import annotations

import dataclasses
import math
import struct
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from autopilot.control.gains import SCHEMES
from autopilot.guidance.limits import LIMIT_RANGES
from autopilot.navigation.params import FIELD_RANGES as NAV_RANGES
from autopilot.validation import ParameterError
from autopilot.vehicle.settings import (
    GCS_FAILSAFE_ACTIONS,
    NAV_FAILSAFE_ACTIONS,
    AutopilotSettings,
)

Getter = Callable[[AutopilotSettings], float]
Setter = Callable[[AutopilotSettings, float], AutopilotSettings]


@dataclass(frozen=True)
class Range:
    """The values a parameter takes: ``lo`` .. ``hi`` (both included) in ``unit``, and why."""

    lo: float
    hi: float
    unit: str
    why: str


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: its id (<= 16 chars), accessors, whether it is integer-valued, its
    description and its range."""

    name: str
    get: Getter
    set: Setter
    integer: bool = False
    doc: str = ""
    range: Range = Range(-math.inf, math.inf, "", "")


# Ranges of the law gains by field name (see the module text).
_GAIN_RANGES: dict[str, Range] = {
    "W1": Range(1e-3, 5.0, "m/s^2", "reaching rate of S1; W1 (m - X_udot) is the surge force "
                "it asks for: 5 m/s^2 is 160 N, 7x the REMUS 100's thrust"),
    "W2": Range(1e-3, 5.0, "m/s^3", "reaching rate of S2; W2 (Iz - N_rdot) / (M2 a13 u + ud) "
                "is the yaw moment it asks for: at 5 and cruise about 250 N m"),
    "phi": Range(1e-3, 1.0, "", "boundary layer of sat(S/phi), units of S; |S(0)| ~ 0.75 on "
                 "the paper's runs: a layer of 1 is no sliding mode"),
    "q": Range(1, 31, "", "odd integer, q < p (real odd roots); larger pairs add no ratio"),
}
_SURFACE = Range(0.01, 10.0, "", "surface coefficient: two decades either side of the paper's "
                 "0.3..1.5; beyond, one term of the surface is all of it")


def _gain_range(field: str) -> Range:
    if field in ("q1", "q2", "p1", "p2"):
        return _GAIN_RANGES["q"]
    return _GAIN_RANGES.get(field, _SURFACE)


def _law_param(scheme: str, field: str, integer: bool) -> ParamSpec:
    def get(s: AutopilotSettings) -> float:
        return float(getattr(s.laws[scheme].gains, field))

    def set_(s: AutopilotSettings, value: float) -> AutopilotSettings:
        cfg = s.laws[scheme]
        # the field is one of this scheme's gains (build_specs lists them from the class)
        law_gains: Any = cfg.gains
        gains = dataclasses.replace(law_gains, **{field: int(value) if integer else value})
        return s.replace(laws={**s.laws, scheme: dataclasses.replace(cfg, gains=gains)})
    return ParamSpec(f"{scheme.upper()}_{field.upper()}", get, set_, integer,
                     f"{scheme.upper()} gain {field}", _gain_range(field))


def _shared_param(name: str, attr: str, field: str, rng: Range) -> ParamSpec:
    """A field of ControllerConfig.<attr> (kinematics or guards), set on every law."""
    def get(s: AutopilotSettings) -> float:
        return float(getattr(getattr(s.law, attr), field))

    def set_(s: AutopilotSettings, value: float) -> AutopilotSettings:
        laws = {}
        for scheme, cfg in s.laws.items():
            sub = dataclasses.replace(getattr(cfg, attr), **{field: value})
            laws[scheme] = dataclasses.replace(cfg, **{attr: sub})
        return s.replace(laws=laws)
    return ParamSpec(name, get, set_, False, f"{attr}.{field} (all laws)", rng)


def _top(name: str, attr: str, doc: str, rng: Range) -> ParamSpec:
    return ParamSpec(name, lambda s: float(getattr(s, attr)),
                     lambda s, v: s.replace(**{attr: v}), False, doc, rng)


def _sub(name: str, attr: str, field: str, doc: str, rng: Range) -> ParamSpec:
    def set_(s: AutopilotSettings, value: float) -> AutopilotSettings:
        return s.replace(**{attr: dataclasses.replace(getattr(s, attr), **{field: value})})
    return ParamSpec(name, lambda s: float(getattr(getattr(s, attr), field)), set_, False, doc,
                     rng)


_KIN_K = Range(0.01, 10.0, "1/s", "rate at which a small position error decays, eq. (9); "
               "kept well below the surfaces' W/phi (50 1/s) so the velocity loop follows")
_KIN_L = Range(0.05, 5.0, "m/s", "largest position-correction velocity, eq. (9): 5 m/s is "
               "twice the top speed; lx tanh(a/lx) is even in lx, so the sign adds nothing")
_SHARED = {
    "kx": _KIN_K, "ky": _KIN_K, "lx": _KIN_L, "ly": _KIN_L,
    "singular_floor": Range(1e-6, 0.1, "", "floor of |x| in |x|^(q/p-1): at 1e-6 the term is "
                            "at most 251x its factor; above 0.1 the floor alters the law "
                            "wherever |x| < 0.1"),
    "divisor_min_m_s": Range(1e-3, 0.5, "m/s", "the yaw law's divisor M2 a13 u + ud is about "
                             "0.5 ud near the reference; a floor above 0.5 m/s would refuse "
                             "the law at cruise"),
    "ud_min_m_s": Range(0.0, 0.2, "m/s", "the laws need ud > 0; at most the lowest planned "
                        "speed, so the law flies every plan"),
    "compensation": Range(0, 1, "", "current compensation (not in the paper): 0 off, the "
                          "paper's laws exactly; 1 on"),
    "ki": Range(0.0, 1.0, "1/s^2", "current estimate from the position error: above 1 the "
                "estimate's loop is faster than the position loop's k it rides on"),
    "kv": Range(0.0, 5.0, "1/s", "current estimate from the sway velocity error: 5 1/s takes "
                "up a current in 0.2 s, the rudder's lag"),
}
_RANGES = {
    "CTRL_SCHEME": Range(0, len(SCHEMES) - 1, "", "index of tsmc, ftsmc, ntsmc, smc"),
    "CTRL_RATE_HZ": Range(10.0, 1000.0, "Hz", "the law runs at most once per sim state (200 Hz "
                          "by default); the boundary-layer step W dt/phi <= 1 bounds it "
                          "from below for given gains"),
    "TELEM_RATE_HZ": Range(0.1, 1000.0, "Hz", "at most the control rate (checked); 0.1: a "
                           "stream every 10 s"),
    "CTRL_EU_INT0": Range(-10.0, 10.0, "m", "starts S1(0) = eu(0) + beta1 sig(eu~(0), q/p); "
                          "at 10 m the reaching phase |S1(0)|/W1 is already 12 s (paper: 0.05)"),
    "FS_STATE_TMO": Range(0.05, 10.0, "s", "10 states at 200 Hz (a loaded machine delays a "
                          "few); 10 s is 25 m blind at 2.5 m/s: longer turns the failsafe off"),
    "FS_GCS_ACTION": Range(0, len(GCS_FAILSAFE_ACTIONS) - 1, "", "index of none, loiter, "
                           "standby"),
    "FS_GCS_TMO": Range(2.0, 600.0, "s", "two 1 Hz heartbeats at least; ten minutes at most"),
    "FB_RECOVER_S": Range(0.05, 60.0, "s", "10 control steps at 200 Hz, so one OK step among "
                          "failures does not switch laws; at most a minute"),
    "FB_SPEED": Range(0.1, 2.5, "m/s", "the REMUS 100's speeds (the fallback may go slower "
                      "than the planner's 0.2 m/s)"),
    "FB_WN": Range(0.05, 2.0, "rad/s", "heading bandwidth; above 2 rad/s a 90-degree error asks "
                   "for 6 rad/s^2 of yaw acceleration, far beyond the rudder"),
    "FB_ZETA": Range(0.2, 5.0, "", "heading damping; below 0.2 the heading overshoots by "
                     "more than half"),
    "FB_KU": Range(0.05, 20.0, "1/s", "speed-loop gain: time constant 20 s .. 50 ms (10 "
                   "control steps)"),
}


def build_specs(settings: AutopilotSettings,
                guidance_params: Mapping[str, str] | None = None) -> list[ParamSpec]:
    """All parameters, in a stable order. ``guidance_params`` maps parameter ids to fields
    of ``settings.guidance``; their ranges are the guidance's own
    (:data:`autopilot.guidance.limits.LIMIT_RANGES`)."""
    r = _RANGES
    specs: list[ParamSpec] = [
        ParamSpec("CTRL_SCHEME", lambda s: float(SCHEMES.index(s.scheme)),
                  lambda s, v: s.replace(scheme=SCHEMES[_index(v, len(SCHEMES))]), True,
                  "active law: 0 tsmc, 1 ftsmc, 2 ntsmc, 3 smc", r["CTRL_SCHEME"]),
        _top("CTRL_RATE_HZ", "rate_hz", "control rate (Hz, sim time)", r["CTRL_RATE_HZ"]),
        _top("TELEM_RATE_HZ", "telem_rate_hz", "default telemetry rate (Hz, sim time)",
             r["TELEM_RATE_HZ"]),
        ParamSpec("CTRL_EU_INT0", lambda s: float(s.law.eu_int0),
                  lambda s, v: s.replace(laws={k: dataclasses.replace(c, eu_int0=v)
                                               for k, c in s.laws.items()}),
                  False, "initial surge-error integral eu~(0) (m)", r["CTRL_EU_INT0"]),
        _top("FS_STATE_TMO", "state_timeout_s", "state age that triggers the failsafe (s)",
             r["FS_STATE_TMO"]),
        ParamSpec("FS_GCS_ACTION", lambda s: float(GCS_FAILSAFE_ACTIONS.index(s.gcs_failsafe)),
                  lambda s, v: s.replace(
                      gcs_failsafe=GCS_FAILSAFE_ACTIONS[_index(v, len(GCS_FAILSAFE_ACTIONS))]),
                  True, "GCS heartbeat loss: 0 none, 1 loiter, 2 standby", r["FS_GCS_ACTION"]),
        _top("FS_GCS_TMO", "gcs_timeout_s", "GCS heartbeat timeout (s)", r["FS_GCS_TMO"]),
        _top("FB_RECOVER_S", "recover_s", "law OK this long (s) before leaving the fallback",
             r["FB_RECOVER_S"]),
        _sub("FB_SPEED", "fallback", "speed_m_s", "fallback speed (m/s)", r["FB_SPEED"]),
        _sub("FB_WN", "fallback", "wn_rad_s", "fallback heading bandwidth (rad/s)", r["FB_WN"]),
        _sub("FB_ZETA", "fallback", "zeta", "fallback heading damping", r["FB_ZETA"]),
        _sub("FB_KU", "fallback", "k_u", "fallback speed gain (1/s)", r["FB_KU"]),
    ]
    for field in ("kx", "ky", "lx", "ly"):
        specs.append(_shared_param(f"KIN_{field.upper()}", "kinematics", field, _SHARED[field]))
    comp = _shared_param("KIN_CUR_COMP", "kinematics", "compensation",
                         _SHARED["compensation"])

    def set_comp(s: AutopilotSettings, value: float) -> AutopilotSettings:
        return comp.set(s, bool(_index(value, 2)))
    specs.append(dataclasses.replace(comp, set=set_comp, integer=True,
                                     doc="current compensation, all laws: 0 off (the "
                                         "paper), 1 on"))
    specs.append(_shared_param("KIN_CUR_KI", "kinematics", "ki", _SHARED["ki"]))
    specs.append(_shared_param("KIN_CUR_KV", "kinematics", "kv", _SHARED["kv"]))
    for name, field in (("GRD_SING_FLOOR", "singular_floor"), ("GRD_DIV_MIN", "divisor_min_m_s"),
                        ("GRD_UD_MIN", "ud_min_m_s")):
        specs.append(_shared_param(name, "guards", field, _SHARED[field]))
    for scheme in SCHEMES:
        for f in dataclasses.fields(type(settings.laws[scheme].gains)):
            specs.append(_law_param(scheme, f.name, f.type in (int, "int")))
    for pid, field in (guidance_params or {}).items():
        specs.append(_sub(pid, "guidance", field, f"guidance {field}",
                          Range(*LIMIT_RANGES[field])))
    specs.extend(_nav_specs())
    for sp in specs:
        assert len(sp.name) <= 16, sp.name
        value = sp.get(settings)
        if not sp.range.lo <= value <= sp.range.hi:   # e.g. a command-line option
            raise ParameterError(f"{sp.name} {value:g}: outside {sp.range.lo:g}.."
                                 f"{sp.range.hi:g} {sp.range.unit} ({sp.range.why})")
    return specs


_NAV_FIELDS = (
    ("NAV_POS_MAX", "max_position_sigma_m", "m", "position uncertainty bound sqrt(P_NN + "
     "P_EE) of the failsafe (NAV_FS_ACTION); below the fixes' noise it trips at once"),
    ("NAV_HDG_SIG", "heading_sigma_deg", "deg", "AHRS heading white noise per sample"),
    ("NAV_YAWR_SIG", "yaw_rate_sigma_deg_s", "deg/s", "AHRS yaw-rate white noise per sample"),
    ("NAV_HBIAS_SIG", "heading_bias_sigma_deg", "deg", "heading bias prior and stationary "
     "sigma"),
    ("NAV_DVL_SIG", "dvl_sigma_floor_m_s", "m/s", "least DVL noise assumed (the sample's "
     "own when larger)"),
    ("NAV_FIX_SIG", "fix_sigma_floor_m", "m", "least fix noise assumed (the fix's own when "
     "larger)"),
    ("NAV_FIX_GATE", "fix_gate_chi2", "", "chi-square gate of a fix's innovation (2 dof; "
     "18.42: p = 1e-4)"),
    ("NAV_DROP_WALK", "dropout_velocity_walk_m_s_sqrt_s", "m/s/sqrt(s)", "the held "
     "velocity's error without bottom lock (random walk density)"),
)


def _nav_specs() -> list[ParamSpec]:
    """The navigation filter's parameters (fields of ``settings.navigation``) and the
    action of its uncertainty failsafe."""
    specs = [_sub(pid, "navigation", field, f"navigation {field}",
                  Range(*NAV_RANGES[field], unit, why))
             for pid, field, unit, why in _NAV_FIELDS]
    specs.append(ParamSpec(
        "NAV_FS_ACTION", lambda s: float(NAV_FAILSAFE_ACTIONS.index(s.nav_failsafe)),
        lambda s, v: s.replace(
            nav_failsafe=NAV_FAILSAFE_ACTIONS[_index(v, len(NAV_FAILSAFE_ACTIONS))]),
        True, "position uncertainty above NAV_POS_MAX: 0 none, 1 loiter, 2 standby",
        Range(0, len(NAV_FAILSAFE_ACTIONS) - 1, "", "index of none, loiter, standby")))
    return specs


def _float32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0] if math.isfinite(x) else x


def _index(value: float, n: int) -> int:
    if value != int(value) or not 0 <= value < n:
        raise ParameterError(f"expected an integer in 0..{n - 1}, got {value!r}")
    return int(value)


class ParamTable:
    """Parameter ids -> settings. :meth:`set` returns the settings to use afterwards."""

    def __init__(self, specs: list[ParamSpec]) -> None:
        self.specs = specs
        self.by_name = {s.name: s for s in specs}
        self.index = {s.name: i for i, s in enumerate(specs)}

    def __len__(self) -> int:
        return len(self.specs)

    def get(self, settings: AutopilotSettings, name: str) -> float:
        return self.by_name[name].get(settings)

    def set(self, settings: AutopilotSettings, name: str, value: float
            ) -> tuple[AutopilotSettings, str | None]:
        """Try to set ``name`` to ``value``: (new settings, None) or (old settings, reason)."""
        spec = self.by_name[name]
        if not math.isfinite(value):
            return settings, f"{name}: expected a finite value, got {value!r}"
        if spec.integer and value != int(value):
            return settings, f"{name}: expected an integer, got {value!r}"
        rng = spec.range
        for bound in (rng.lo, rng.hi):
            if value == _float32(bound):
                value = bound       # the REAL32 of a bound, as every PARAM_SET carries it
        if not rng.lo <= value <= rng.hi:
            unit = f" {rng.unit}" if rng.unit else ""
            return settings, (f"{name} {value:g}: outside {rng.lo:g}..{rng.hi:g}{unit} "
                              f"({rng.why})")
        try:
            return spec.set(settings, value), None
        except (ParameterError, ValueError, TypeError) as exc:
            return settings, f"{name}: {exc}"
