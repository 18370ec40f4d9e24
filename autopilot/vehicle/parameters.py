"""The autopilot's settings as MAVLink parameters (parameter microservice).

Every parameter is sent as MAV_PARAM_TYPE_REAL32; integer-valued parameters (the exponents
p and q, CTRL_SCHEME, FS_GCS_ACTION) must be set to integral values. A set builds new
settings through the validating dataclasses, so an invalid value (phi <= 0, an even
exponent, q >= p, a negative gain ...) is refused and the unchanged value echoed.

Naming: ``<SCHEME>_<FIELD>`` for law gains (TSMC_W1, FTSMC_ALPHA1, NTSMC_C2, SMC_LAMBDA1,
...), ``KIN_*`` desired-velocity gains and ``GRD_*`` guards (shared by all laws),
``CTRL_*`` control, ``FS_*`` failsafes, ``FB_*`` fallback law, ``GUID_*`` / ``LOIT_*``
guidance.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from autopilot.control.gains import SCHEMES
from autopilot.validation import ParameterError
from autopilot.vehicle.settings import GCS_FAILSAFE_ACTIONS, AutopilotSettings

Getter = Callable[[AutopilotSettings], float]
Setter = Callable[[AutopilotSettings, float], AutopilotSettings]


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: its id (<= 16 chars), accessors and whether it is integer-valued."""

    name: str
    get: Getter
    set: Setter
    integer: bool = False
    doc: str = ""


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
                     f"{scheme.upper()} gain {field}")


def _shared_param(name: str, attr: str, field: str) -> ParamSpec:
    """A field of ControllerConfig.<attr> (kinematics or guards), set on every law."""
    def get(s: AutopilotSettings) -> float:
        return float(getattr(getattr(s.law, attr), field))

    def set_(s: AutopilotSettings, value: float) -> AutopilotSettings:
        laws = {}
        for scheme, cfg in s.laws.items():
            sub = dataclasses.replace(getattr(cfg, attr), **{field: value})
            laws[scheme] = dataclasses.replace(cfg, **{attr: sub})
        return s.replace(laws=laws)
    return ParamSpec(name, get, set_, False, f"{attr}.{field} (all laws)")


def _top(name: str, attr: str, doc: str) -> ParamSpec:
    return ParamSpec(name, lambda s: float(getattr(s, attr)),
                     lambda s, v: s.replace(**{attr: v}), False, doc)


def _sub(name: str, attr: str, field: str, doc: str) -> ParamSpec:
    def set_(s: AutopilotSettings, value: float) -> AutopilotSettings:
        return s.replace(**{attr: dataclasses.replace(getattr(s, attr), **{field: value})})
    return ParamSpec(name, lambda s: float(getattr(getattr(s, attr), field)), set_, False, doc)


def build_specs(settings: AutopilotSettings,
                guidance_params: dict[str, str] | None = None) -> list[ParamSpec]:
    """All parameters, in a stable order. ``guidance_params`` maps parameter ids to fields
    of ``settings.guidance``."""
    specs: list[ParamSpec] = [
        ParamSpec("CTRL_SCHEME", lambda s: float(SCHEMES.index(s.scheme)),
                  lambda s, v: s.replace(scheme=SCHEMES[_index(v, len(SCHEMES))]), True,
                  "active law: 0 tsmc, 1 ftsmc, 2 ntsmc, 3 smc"),
        _top("CTRL_RATE_HZ", "rate_hz", "control rate (Hz, sim time)"),
        _top("TELEM_RATE_HZ", "telem_rate_hz", "default telemetry rate (Hz, sim time)"),
        ParamSpec("CTRL_EU_INT0", lambda s: float(s.law.eu_int0),
                  lambda s, v: s.replace(laws={k: dataclasses.replace(c, eu_int0=v)
                                               for k, c in s.laws.items()}),
                  False, "initial surge-error integral eu~(0)"),
        _top("FS_STATE_TMO", "state_timeout_s", "state age that triggers the failsafe (s)"),
        ParamSpec("FS_GCS_ACTION", lambda s: float(GCS_FAILSAFE_ACTIONS.index(s.gcs_failsafe)),
                  lambda s, v: s.replace(
                      gcs_failsafe=GCS_FAILSAFE_ACTIONS[_index(v, len(GCS_FAILSAFE_ACTIONS))]),
                  True, "GCS heartbeat loss: 0 none, 1 loiter, 2 standby"),
        _top("FS_GCS_TMO", "gcs_timeout_s", "GCS heartbeat timeout (s)"),
        _top("FB_RECOVER_S", "recover_s", "law OK this long (s) before leaving the fallback"),
        _sub("FB_SPEED", "fallback", "speed_m_s", "fallback speed (m/s)"),
        _sub("FB_WN", "fallback", "wn_rad_s", "fallback heading bandwidth (rad/s)"),
        _sub("FB_ZETA", "fallback", "zeta", "fallback heading damping"),
        _sub("FB_KU", "fallback", "k_u", "fallback speed gain (1/s)"),
    ]
    for field in ("kx", "ky", "lx", "ly"):
        specs.append(_shared_param(f"KIN_{field.upper()}", "kinematics", field))
    for name, field in (("GRD_SING_FLOOR", "singular_floor"), ("GRD_DIV_MIN", "divisor_min_m_s"),
                        ("GRD_UD_MIN", "ud_min_m_s")):
        specs.append(_shared_param(name, "guards", field))
    for scheme in SCHEMES:
        for f in dataclasses.fields(type(settings.laws[scheme].gains)):
            specs.append(_law_param(scheme, f.name, f.type in (int, "int")))
    for pid, field in (guidance_params or {}).items():
        specs.append(_sub(pid, "guidance", field, f"guidance {field}"))
    for sp in specs:
        assert len(sp.name) <= 16, sp.name
    return specs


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
        try:
            return spec.set(settings, value), None
        except (ParameterError, ValueError, TypeError) as exc:
            return settings, f"{name}: {exc}"
