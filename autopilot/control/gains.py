"""Gains of the desired-velocity design and of the four sliding-mode laws.

Defaults are the section-5 values of the paper; :func:`load_gains` overrides them from YAML.
Each dataclass validates itself on construction (``phi > 0``, odd exponents with q < p,
positive gains), so a law never runs with gains that break its derivation.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from autopilot.model.vehicle import VehicleParams
from autopilot.validation import (
    ParameterError,
    fail,
    from_mapping,
    load_yaml_mapping,
    require_finite,
    require_odd_ratio,
    require_positive,
)

PAPER_GAINS = "paper"
"""The ``--gains`` value that asks for the paper's section-5 gains whatever the vehicle names."""

SCHEMES = ("tsmc", "ftsmc", "ntsmc", "smc")
TERMINAL_SCHEMES = ("tsmc", "ftsmc", "ntsmc")


@dataclass(frozen=True)
class KinematicGains:
    """Gains of the desired velocities, eq. (9): ``k > 0`` (1/s), ``l != 0`` (m/s).

    ``compensation`` (default off: the paper's laws exactly), ``ki`` (1/s^2), ``kv`` (1/s)
    and ``current_max_m_s`` are the current compensation, not in the paper: the earth-fixed
    current estimated by integral action on the position error (``ki``) and on the sway
    velocity error (``kv``), ``|c| <= current_max_m_s``, used in the laws' model in the
    velocity relative to the water (derivation and anti-windup in
    :mod:`autopilot.control.laws`). The gains' defaults are those tuned on
    ``remus100-prestero-2001`` (docs/realism.md).
    """

    kx: float = 0.5
    ky: float = 0.5
    lx: float = 2.0
    ly: float = 2.0
    compensation: bool = False
    ki: float = 0.05
    kv: float = 0.5
    current_max_m_s: float = 1.0

    def __post_init__(self) -> None:
        require_positive(self, "kx", "ky", "current_max_m_s")
        require_finite(self, "lx", "ly", "ki", "kv")
        for name in ("lx", "ly"):
            if getattr(self, name) == 0:
                fail(name, "a non-zero value", 0.0)
        for name in ("ki", "kv"):
            if getattr(self, name) < 0:
                fail(name, "an integral gain >= 0", getattr(self, name))
        if not isinstance(self.compensation, bool):
            fail("compensation", "true or false", self.compensation)


@dataclass(frozen=True)
class Guards:
    """Numerical guards shared by the laws.

    singular_floor
        TSMC/FTSMC need ``|x|**(q/p - 1)`` (x = eu~ or ev), singular at x = 0. The base is
        floored at this value, so the term is at most ``singular_floor**(q/p - 1)`` times
        its factor (1e-3 with q/p = 3/5 gives at most 15.8). On the sliding surface the
        product ``eu |eu~|**(q/p-1)`` is bounded anyway; the floor only acts off it.
    divisor_min_m_s
        The yaw law divides by ``M3 (M2 a13 u + ud)``; below this value of
        ``M2 a13 u + ud`` (m/s) the law reports ``DIVISOR_SMALL`` instead of dividing.
    ud_min_m_s
        The laws assume ``ud > 0``; at or below this value they report ``UD_NONPOSITIVE``.
    """

    singular_floor: float = 1e-3
    divisor_min_m_s: float = 0.02
    ud_min_m_s: float = 0.0

    def __post_init__(self) -> None:
        require_positive(self, "singular_floor", "divisor_min_m_s")
        require_finite(self, "ud_min_m_s")
        if self.ud_min_m_s < 0:
            fail("ud_min_m_s", "a value >= 0", self.ud_min_m_s)


def _check_law(obj: object, positive: tuple[str, ...], ratios: tuple[tuple[str, str], ...]) -> None:
    require_positive(obj, *positive)
    for q, p in ratios:
        require_odd_ratio(obj, q, p)


@dataclass(frozen=True)
class TSMCGains:
    """TSMC, eqs. (18)-(25): S1 = eu + beta1 eu~^(q1/p1), eq. (18), S2 = ev' + beta2
    ev^(q2/p2), eq. (19); laws eq. (24), eq. (25)."""

    beta1: float = 1.5
    beta2: float = 1.0
    q1: int = 3
    p1: int = 5
    q2: int = 3
    p2: int = 5
    W1: float = 0.5
    W2: float = 0.15
    phi: float = 0.01

    def __post_init__(self) -> None:
        _check_law(self, ("beta1", "beta2", "W1", "W2", "phi"), (("q1", "p1"), ("q2", "p2")))


@dataclass(frozen=True)
class FTSMCGains:
    """FTSMC, eqs. (33)-(36): TSMC surfaces plus ``alpha1 eu~`` and ``alpha2 ev``, eq. (33),
    eq. (34); laws eq. (35), eq. (36)."""

    alpha1: float = 1.0
    alpha2: float = 1.0
    beta1: float = 1.5
    beta2: float = 1.0
    q1: int = 3
    p1: int = 5
    q2: int = 3
    p2: int = 5
    W1: float = 0.5
    W2: float = 0.25
    phi: float = 0.01

    def __post_init__(self) -> None:
        _check_law(self, ("alpha1", "alpha2", "beta1", "beta2", "W1", "W2", "phi"),
                   (("q1", "p1"), ("q2", "p2")))


@dataclass(frozen=True)
class NTSMCGains:
    """NTSMC, eqs. (44)-(49): S1 = eu~ + c1 eu^(p1/q1), eq. (44), S2 = ev + c2 ev'^(p2/q2),
    eq. (45); laws eq. (48), eq. (49)."""

    c1: float = 0.5
    c2: float = 0.3
    q1: int = 3
    p1: int = 5
    q2: int = 3
    p2: int = 5
    W1: float = 1.4
    W2: float = 1.0
    phi: float = 0.01

    def __post_init__(self) -> None:
        _check_law(self, ("c1", "c2", "W1", "W2", "phi"), (("q1", "p1"), ("q2", "p2")))
        # The law needs sig(x, 2 - p/q) with a positive exponent: 1 < p/q < 2.
        for q, p in (("q1", "p1"), ("q2", "p2")):
            if getattr(self, p) >= 2 * getattr(self, q):
                fail(p, f"{p} < 2 {q} (p/q < 2, else the NTSMC law is singular)",
                     getattr(self, p))


@dataclass(frozen=True)
class SMCGains:
    """Conventional SMC baseline: S1 = eu + lambda1 eu~, S2 = ev' + lambda2 ev.

    Not in the paper. The defaults are FTSMC's with the terminal terms removed
    (lambda = alpha = 1, W1 = 0.5, W2 = 0.25), so the comparison isolates the terminal term.
    """

    lambda1: float = 1.0
    lambda2: float = 1.0
    W1: float = 0.5
    W2: float = 0.25
    phi: float = 0.01

    def __post_init__(self) -> None:
        _check_law(self, ("lambda1", "lambda2", "W1", "W2", "phi"), ())


LawGains = TSMCGains | FTSMCGains | NTSMCGains | SMCGains
_GAIN_CLASSES: dict[str, type[LawGains]] = {
    "tsmc": TSMCGains,
    "ftsmc": FTSMCGains,
    "ntsmc": NTSMCGains,
    "smc": SMCGains,
}


@dataclass(frozen=True)
class ControllerConfig:
    """Everything one law needs: scheme, its gains, kinematic gains, guards, eu~(0)."""

    scheme: str
    gains: LawGains
    kinematics: KinematicGains = field(default_factory=KinematicGains)
    guards: Guards = field(default_factory=Guards)
    eu_int0: float = 0.05

    def __post_init__(self) -> None:
        if self.scheme not in SCHEMES:
            fail("scheme", f"one of {list(SCHEMES)}", self.scheme)
        if not isinstance(self.gains, _GAIN_CLASSES[self.scheme]):
            fail("gains", f"{_GAIN_CLASSES[self.scheme].__name__}", type(self.gains).__name__)
        require_finite(self, "eu_int0")


def default_config(scheme: str) -> ControllerConfig:
    """The paper's section-5 configuration for ``scheme``."""
    if scheme not in SCHEMES:
        raise ParameterError(f"field 'scheme': expected one of {list(SCHEMES)}, got {scheme!r}")
    return ControllerConfig(scheme=scheme, gains=_GAIN_CLASSES[scheme]())


def load_gains(scheme: str, path: Path | None = None) -> ControllerConfig:
    """Configuration for ``scheme``: paper defaults, overridden by a YAML file if given.

    The file may hold the sections ``kinematics``, ``guards``, ``eu_int0`` and one section
    per scheme (``tsmc``, ``ftsmc``, ``ntsmc``, ``smc``); absent keys keep their defaults.
    """
    base = default_config(scheme)
    if path is None:
        return base
    data = load_yaml_mapping(path)
    allowed = {"kinematics", "guards", "eu_int0", *SCHEMES}
    unknown = sorted(set(data) - allowed)
    try:
        if unknown:
            raise ParameterError(
                f"field '{unknown[0]}': unknown section; expected one of {sorted(allowed)}"
            )
        gains: LawGains = from_mapping(_GAIN_CLASSES[scheme], data.get(scheme) or {},
                                       prefix=f"{scheme}.")
        kin = from_mapping(KinematicGains, data.get("kinematics") or {}, prefix="kinematics.")
        guards = from_mapping(Guards, data.get("guards") or {}, prefix="guards.")
        eu_int0 = data.get("eu_int0", base.eu_int0)
        return ControllerConfig(scheme=scheme, gains=gains, kinematics=kin, guards=guards,
                                eu_int0=eu_int0)
    except ParameterError as exc:
        raise ParameterError(f"{path}: {exc}") from None


def shipped_gains() -> list[str]:
    """Names of the gains files shipped in ``autopilot/control`` (``gains-*.yaml``)."""
    base = resources.files("autopilot.control")
    return sorted(p.name[:-5] for p in base.iterdir()
                  if p.name.startswith("gains-") and p.name.endswith(".yaml"))


def gains_path(name_or_path: str | Path) -> Path:
    """The file of a gains name (shipped in ``autopilot/control``, with or without
    ``.yaml``) or path.

    Raises
    ------
    ParameterError
        Neither a file nor a shipped name; the message lists the shipped ones.
    """
    path = Path(name_or_path)
    if path.is_file():
        return path
    stem = str(name_or_path)[:-5] if str(name_or_path).endswith(".yaml") else str(name_or_path)
    shipped = resources.files("autopilot.control") / f"{stem}.yaml"
    if "/" not in stem and shipped.is_file():
        return Path(str(shipped))
    raise ParameterError(f"{name_or_path}: no such gains file; shipped: {shipped_gains()} "
                         f"(or '{PAPER_GAINS}' for the paper's)")


def resolve_gains(vehicle: VehicleParams, explicit: str | Path | None = None) -> Path | None:
    """The gains file that flies ``vehicle``: ``explicit`` if given (a name or path, or
    ``'paper'`` for the paper's section-5 gains: None), else the file the vehicle names
    (``VehicleParams.gains``), else None (the paper's gains).

    Raises
    ------
    ParameterError
        The file does not exist (the vehicle's: its name and field are named).
    """
    if explicit is not None:
        return None if str(explicit) == PAPER_GAINS else gains_path(explicit)
    if vehicle.gains is None:
        return None
    try:
        return gains_path(vehicle.gains)
    except ParameterError as exc:
        raise ParameterError(f"vehicle {vehicle.name}: field 'gains': {exc}") from None


def gains_label(path: Path | None) -> str:
    """How a start line names the gains that fly: the file's stem, or 'paper' (section 5)."""
    return PAPER_GAINS + " (section 5)" if path is None else str(path)

