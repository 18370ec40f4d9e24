"""Parameters of the REMUS 100 truth models: hydrodynamics, rudder and propeller.

Each truth vehicle is one YAML file in ``sim/vehicles/`` (every number with its source in a
comment) loaded into the frozen dataclass :class:`TruthVehicle`. Validation runs on
construction and names the field; :func:`load_truth` adds the file name.

Two hydrodynamic models are implemented (``model`` field):

- ``prestero-2001``: Prestero's horizontal-plane equations and coefficients as written
  (:class:`PresteroHydro`); his sign convention, positive rudder gives negative yaw moment.
- ``fossen-2021``: Fossen's REMUS 100 (Handbook 2021 sec. 8.4, PythonVehicleSimulator
  ``remus100.py``) restricted to surge, sway and yaw (:class:`FossenHydro`); the mass and
  added mass follow from the spheroid geometry, as in his code.

Both take a rudder angle and a propeller shaft speed, so both need :class:`RudderParams` and
:class:`PropellerParams`; a file without them is refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

from autopilot.validation import (
    ParameterError,
    fail,
    load_dataclass,
    require_finite,
    require_positive,
    shipped_names,
    shipped_path,
)

VEHICLE_DIR = "vehicles"
MODELS = ("prestero-2001", "fossen-2021")
PlantScale = tuple[tuple[str, float], ...]
"""Factors on coefficients of a truth model's hydrodynamic section, ``((name, factor), ...)``
(:func:`scale_truth`)."""
SCALE_FACTOR_MAX = 100.0
"""Largest factor (and 1 / smallest) :func:`scale_truth` accepts."""
RUDDER_LIMIT_MAX_DEG = 45.0
TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class RudderParams:
    """Rudder servo: first-order lag towards the command, rate limit, angle limit.

    delta' = clip((delta_c - delta) / time_constant_s, -rate, +rate), |delta_c| <= limit.

    Parameters
    ----------
    limit_deg : float
        Angle limit, in (0, 45] deg.
    time_constant_s : float
        Lag time constant (> 0).
    rate_limit_deg_s : float or None
        Largest angular rate (> 0); None: no rate limit.
    """

    limit_deg: float
    time_constant_s: float
    rate_limit_deg_s: float | None = None
    limit_rad: float = field(init=False, repr=False)
    rate_limit_rad_s: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        require_positive(self, "limit_deg", "time_constant_s")
        if self.limit_deg > RUDDER_LIMIT_MAX_DEG:
            fail("limit_deg", f"a rudder limit <= {RUDDER_LIMIT_MAX_DEG:g} deg", self.limit_deg)
        if self.rate_limit_deg_s is not None:
            require_positive(self, "rate_limit_deg_s")
        object.__setattr__(self, "limit_rad", math.radians(self.limit_deg))
        rate = math.inf if self.rate_limit_deg_s is None else math.radians(self.rate_limit_deg_s)
        object.__setattr__(self, "rate_limit_rad_s", rate)


@dataclass(frozen=True)
class PropellerParams:
    """Propeller: shaft speed with a first-order lag and a limit; thrust from a linear K_T(J).

    omega' = (omega_c - omega) / time_constant_s with |omega_c| <= max_rpm (and omega_c >= 0
    unless ``reverse``). Thrust, after Fossen's ``remus100.py`` (Wageningen B-series fit,
    K_T(J) = kt0 + kt_slope J, J = V_a / (n D), V_a = (1 - w) u_r, n in rev/s):

        n > 0:  T = s (1 - t) rho D^4 (kt0 n^2 + kt_slope (V_a / D) n)
        n <= 0: T = s (1 - t) rho D^4 kt0 n |n|          (braking, no advance term)

    ``s`` is ``thrust_scale`` unless the three ``calibration_*`` fields are given; then ``s``
    is solved so that T(calibration_rpm, calibration_speed_m_s) = calibration_thrust_N.

    Parameters
    ----------
    max_rpm : float
        Shaft speed limit (> 0).
    time_constant_s : float
        Shaft speed lag (> 0).
    reverse : bool
        Whether negative shaft speed may be commanded.
    diameter_m, kt0, kt_slope : float
        Propeller diameter (> 0), K_T at J = 0 (> 0) and dK_T/dJ (<= 0).
    wake_fraction, thrust_deduction : float
        w and t, each in [0, 1).
    rho_kg_m3 : float
        Water density (> 0).
    thrust_scale : float
        s when no calibration is given (> 0).
    calibration_thrust_N, calibration_rpm, calibration_speed_m_s : float or None
        A measured thrust at one shaft speed and forward speed; all three or none.
    """

    max_rpm: float
    time_constant_s: float
    diameter_m: float
    kt0: float
    kt_slope: float
    wake_fraction: float
    thrust_deduction: float
    reverse: bool = False
    rho_kg_m3: float = 1026.0
    thrust_scale: float = 1.0
    calibration_thrust_N: float | None = None
    calibration_rpm: float | None = None
    calibration_speed_m_s: float | None = None
    scale: float = field(init=False, repr=False)
    max_rad_s: float = field(init=False, repr=False)
    c_quad: float = field(init=False, repr=False)
    c_adv: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        require_positive(self, "max_rpm", "time_constant_s", "diameter_m", "kt0", "rho_kg_m3",
                         "thrust_scale")
        require_finite(self, "kt_slope", "wake_fraction", "thrust_deduction")
        if self.kt_slope > 0:
            fail("kt_slope", "dK_T/dJ <= 0 (thrust falls with advance ratio)", self.kt_slope)
        for name in ("wake_fraction", "thrust_deduction"):
            if not 0.0 <= getattr(self, name) < 1.0:
                fail(name, "a fraction in [0, 1)", getattr(self, name))
        cal = ("calibration_thrust_N", "calibration_rpm", "calibration_speed_m_s")
        given = [getattr(self, n) is not None for n in cal]
        if any(given) and not all(given):
            missing = [n for n, g in zip(cal, given, strict=True) if not g][0]
            fail(missing, "all three calibration_* fields or none", None)
        d, rho = self.diameter_m, self.rho_kg_m3
        unit_quad = (1.0 - self.thrust_deduction) * rho * d**4 * self.kt0
        unit_adv = (1.0 - self.thrust_deduction) * rho * d**3 * self.kt_slope \
            * (1.0 - self.wake_fraction)
        scale = self.thrust_scale
        if (self.calibration_thrust_N is not None and self.calibration_rpm is not None
                and self.calibration_speed_m_s is not None):
            require_positive(self, *cal)
            n = self.calibration_rpm / 60.0
            unit = unit_quad * n * n + unit_adv * self.calibration_speed_m_s * n
            if unit <= 0:
                fail("calibration_speed_m_s",
                     "an advance ratio where the K_T(J) line gives positive thrust",
                     self.calibration_speed_m_s)
            scale = self.calibration_thrust_N / unit
        object.__setattr__(self, "scale", scale)
        object.__setattr__(self, "max_rad_s", self.max_rpm * TWO_PI / 60.0)
        # In shaft speed omega (rad/s): T = c_quad omega|omega| + c_adv u_r omega (omega > 0).
        object.__setattr__(self, "c_quad", scale * unit_quad / TWO_PI**2)
        object.__setattr__(self, "c_adv", scale * unit_adv / TWO_PI)

    def thrust_N(self, omega_rad_s: float, u_r_m_s: float) -> float:
        """Propeller thrust (N) at shaft speed ``omega_rad_s`` and relative surge speed."""
        if omega_rad_s > 0.0:
            return self.c_quad * omega_rad_s * omega_rad_s + self.c_adv * u_r_m_s * omega_rad_s
        return self.c_quad * omega_rad_s * abs(omega_rad_s)


@dataclass(frozen=True)
class PresteroHydro:
    """Prestero (2001) horizontal-plane coefficients (xg = yg = zg = 0), his sign convention.

    Equations of motion (Prestero 2001, ch. 4-5; velocities relative to the water):

        (m - X_udot) u' = X_uu u|u| + (m + X_vr) v r + X_rr r^2 + T
        (m - Y_vdot) v' - Y_rdot r' = Y_vv v|v| + Y_rr r|r| + Y_uv u v + (Y_ur - m) u r
                                      + Y_uudr u^2 delta
        -N_vdot v' + (Iz - N_rdot) r' = N_vv v|v| + N_rr r|r| + N_uv u v + N_ur u r
                                        + N_uudr u^2 delta

    The lift and cross terms already contain the added-mass Coriolis terms; none is added.
    """

    m_kg: float
    Iz_kg_m2: float
    X_udot_kg: float
    Y_vdot_kg: float
    N_rdot_kg_m2: float
    Y_rdot_kg_m: float
    N_vdot_kg_m: float
    X_uu_kg_m: float
    X_vr_kg: float
    X_rr_kg_m: float
    Y_vv_kg_m: float
    Y_rr_kg_m: float
    Y_uv_kg_m: float
    Y_ur_kg: float
    Y_uudr_kg_m: float
    N_vv_kg: float
    N_rr_kg_m2: float
    N_uv_kg: float
    N_ur_kg_m: float
    N_uudr_kg: float

    def __post_init__(self) -> None:
        require_positive(self, "m_kg", "Iz_kg_m2")
        require_finite(self, *[n for n in self.__dataclass_fields__ if n[0] in "XYN"])
        for name in ("X_uu_kg_m", "Y_vv_kg_m", "N_rr_kg_m2"):
            if getattr(self, name) >= 0:
                fail(name, "a negative quadratic drag coefficient (< 0)", getattr(self, name))
        if self.m_kg - self.X_udot_kg <= 0:
            fail("X_udot_kg", "m_kg - X_udot_kg > 0 (positive surge inertia)", self.X_udot_kg)
        a, b = self.m_kg - self.Y_vdot_kg, -self.Y_rdot_kg_m
        c, d = -self.N_vdot_kg_m, self.Iz_kg_m2 - self.N_rdot_kg_m2
        if a <= 0:
            fail("Y_vdot_kg", "m_kg - Y_vdot_kg > 0 (positive sway inertia)", self.Y_vdot_kg)
        if d <= 0 or a * d - b * c <= 0:
            fail("N_rdot_kg_m2", "a positive definite sway-yaw mass matrix", self.N_rdot_kg_m2)
        if self.N_uudr_kg == 0:
            fail("N_uudr_kg", "a non-zero rudder yaw moment coefficient", self.N_uudr_kg)


@dataclass(frozen=True)
class FossenHydro:
    """Fossen (2021) REMUS 100, surge/sway/yaw. Mass and added mass from the spheroid.

    Derived (Fossen 2021 sec. 8.4.2; PythonVehicleSimulator ``remus100.py``): a = L/2,
    b = D/2, m = 4/3 pi rho a b^2, Iz = m (a^2 + b^2) / 5, added mass from Lamb's k-factors
    (A11 = k1 m, A22 = k2 m, A66 = k' Iz), linear damping d_i = M_ii / T_i with the surge and
    sway ones faded by exp(-decay U_r), surge drag 1/2 rho Cd pi b^2, the rudder force
    1/2 rho U_r^2 A_r CL_delta delta at x_r.

    Parameters
    ----------
    length_m, diameter_m, rho_kg_m3 : float
        Hull length and diameter, water density.
    cd_surge : float
        Drag coefficient on the frontal area pi b^2 (Allen et al. 2000).
    crossflow_cd_2d : float
        2-D cross-flow drag coefficient of the hull section (Hoerner).
    T_surge_s, T_sway_s, T_yaw_s : float
        Time constants of the low-speed linear damping.
    damping_decay_s_m : float
        The surge and sway linear damping are multiplied by exp(-decay U_r).
    rudder_area_m2, rudder_cl_delta, rudder_x_m : float
        Rudder area, lift slope (1/rad) and longitudinal position (< 0: aft).
    """

    length_m: float
    diameter_m: float
    rho_kg_m3: float
    cd_surge: float
    crossflow_cd_2d: float
    T_surge_s: float
    T_sway_s: float
    T_yaw_s: float
    damping_decay_s_m: float
    rudder_area_m2: float
    rudder_cl_delta: float
    rudder_x_m: float
    m_kg: float = field(init=False)
    Iz_kg_m2: float = field(init=False)
    A11_kg: float = field(init=False)
    A22_kg: float = field(init=False)
    A66_kg_m2: float = field(init=False)

    def __post_init__(self) -> None:
        require_positive(self, "length_m", "diameter_m", "rho_kg_m3", "T_surge_s", "T_sway_s",
                         "T_yaw_s", "rudder_area_m2", "rudder_cl_delta")
        require_finite(self, "cd_surge", "crossflow_cd_2d", "damping_decay_s_m", "rudder_x_m")
        for name in ("cd_surge", "crossflow_cd_2d", "damping_decay_s_m"):
            if getattr(self, name) < 0:
                fail(name, "a value >= 0", getattr(self, name))
        if self.diameter_m >= self.length_m:
            fail("diameter_m", "a diameter smaller than the length (prolate spheroid)",
                 self.diameter_m)
        if self.rudder_x_m == 0:
            fail("rudder_x_m", "a rudder away from the origin (non-zero lever arm)", 0.0)
        a, b = 0.5 * self.length_m, 0.5 * self.diameter_m
        m = 4.0 / 3.0 * math.pi * self.rho_kg_m3 * a * b * b
        iz = 0.2 * m * (a * a + b * b)
        # Lamb's k-factors of a prolate spheroid (Fossen 2021 sec. 8.4.2).
        e = math.sqrt(1.0 - (b / a) ** 2)
        log = math.log((1.0 + e) / (1.0 - e))
        alpha0 = 2.0 * (1.0 - e * e) / e**3 * (0.5 * log - e)
        beta0 = 1.0 / (e * e) - (1.0 - e * e) / (2.0 * e**3) * log
        k1 = alpha0 / (2.0 - alpha0)
        k2 = beta0 / (2.0 - beta0)
        kp = e**4 * (beta0 - alpha0) / (
            (2.0 - e * e) * (2.0 * e * e - (2.0 - e * e) * (beta0 - alpha0)))
        for key, value in (("m_kg", m), ("Iz_kg_m2", iz), ("A11_kg", k1 * m),
                           ("A22_kg", k2 * m), ("A66_kg_m2", kp * iz)):
            object.__setattr__(self, key, value)


@dataclass(frozen=True)
class TruthVehicle:
    """A truth model: hydrodynamics (one of :data:`MODELS`), rudder and propeller.

    Parameters
    ----------
    name : str
        Identifier (file stem).
    model : str
        'prestero-2001' (needs ``prestero``) or 'fossen-2021' (needs ``fossen``).
    rudder, propeller : RudderParams, PropellerParams
        Both hydrodynamic models take a rudder angle and a shaft speed: both are required.
    """

    name: str
    model: str
    rudder: RudderParams | None = None
    propeller: PropellerParams | None = None
    prestero: PresteroHydro | None = None
    fossen: FossenHydro | None = None
    description: str = ""
    source: str = ""

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            fail("model", f"one of {list(MODELS)}", self.model)
        section = "prestero" if self.model == "prestero-2001" else "fossen"
        other = "fossen" if section == "prestero" else "prestero"
        if getattr(self, section) is None:
            fail(section, f"the '{section}' coefficients (model is {self.model})", None)
        if getattr(self, other) is not None:
            fail(other, f"no '{other}' section (model is {self.model})", "a mapping")
        if self.rudder is None:
            fail("rudder", f"a rudder model (the {self.model} hydrodynamics take a rudder "
                           "angle)", None)
        if self.propeller is None:
            fail("propeller", f"a propeller model (the {self.model} hydrodynamics take a "
                              "propeller thrust)", None)


HYDRO_COEFFICIENTS = {
    "prestero-2001": ("X_udot_kg", "Y_vdot_kg", "N_rdot_kg_m2", "Y_rdot_kg_m", "N_vdot_kg_m",
                      "X_uu_kg_m", "X_vr_kg", "X_rr_kg_m", "Y_vv_kg_m", "Y_rr_kg_m",
                      "Y_uv_kg_m", "Y_ur_kg", "Y_uudr_kg_m", "N_vv_kg", "N_rr_kg_m2",
                      "N_uv_kg", "N_ur_kg_m", "N_uudr_kg"),
    "fossen-2021": ("cd_surge", "crossflow_cd_2d", "T_surge_s", "T_sway_s", "T_yaw_s",
                    "damping_decay_s_m", "rudder_cl_delta"),
}
"""The hydrodynamic coefficients of each model's section (no mass, inertia or geometry):
what a Monte Carlo perturbs when it scales "every coefficient" of a truth model."""


def scalable_names(truth: TruthVehicle) -> tuple[str, ...]:
    """The numeric fields of ``truth``'s hydrodynamic section (``prestero`` or ``fossen``),
    the names :func:`scale_truth` accepts."""
    section = truth.prestero if truth.model == "prestero-2001" else truth.fossen
    return tuple(f.name for f in fields(section) if f.init)  # type: ignore[arg-type]


def scale_truth(truth: TruthVehicle, scale: PlantScale) -> TruthVehicle:
    """``truth`` with coefficients of its hydrodynamic section multiplied by factors.

    ``scale``: ``((name, factor), ...)``, each name a field of the model's section
    (:func:`scalable_names`, e.g. ``N_uudr_kg`` for Prestero's rudder moment) at most once,
    each factor finite and in [1 / SCALE_FACTOR_MAX, SCALE_FACTOR_MAX]. The scaled section
    is validated again (a factor that makes it non-physical is refused) and the vehicle's
    ``name`` keeps its own: the run's record carries the factors.

    Raises
    ------
    ParameterError
        An unknown or repeated name (the known names listed), a factor out of range, or a
        scaled section that fails its checks (the field named).
    """
    if not scale:
        return truth
    names = scalable_names(truth)
    section_name = "prestero" if truth.model == "prestero-2001" else "fossen"
    section = getattr(truth, section_name)
    changes: dict[str, float] = {}
    for name, factor in scale:
        if name not in names:
            raise ParameterError(f"plant scale '{name}': not a coefficient of the "
                                 f"{truth.model} model; expected one of {list(names)}")
        if name in changes:
            raise ParameterError(f"plant scale '{name}': given twice")
        if isinstance(factor, bool) or not isinstance(factor, (int, float)) \
                or not math.isfinite(factor) \
                or not 1.0 / SCALE_FACTOR_MAX <= factor <= SCALE_FACTOR_MAX:
            raise ParameterError(f"plant scale '{name}': expected a factor in "
                                 f"[{1.0 / SCALE_FACTOR_MAX:g}, {SCALE_FACTOR_MAX:g}], "
                                 f"got {factor!r}")
        changes[name] = getattr(section, name) * float(factor)
    try:
        scaled = replace(section, **changes)
    except ParameterError as exc:
        raise ParameterError(f"plant scale {dict(scale)}: {section_name}: {exc}") from None
    return replace(truth, **{section_name: scaled})


def truth_names() -> list[str]:
    """Names of the truth-model files shipped in ``sim/vehicles``."""
    return shipped_names("sim", VEHICLE_DIR)


def load_truth(name_or_path: str | Path, scale: PlantScale = ()) -> TruthVehicle:
    """Load a truth vehicle from a YAML path, or by name from the shipped set, with the
    coefficient factors ``scale`` applied (:func:`scale_truth`; default none).

    Raises
    ------
    ParameterError
        The file is missing, unreadable, or a field is missing, unknown or non-physical;
        the message names the file and the field. A bad scale names the coefficient.
    """
    path = shipped_path(name_or_path, "sim", VEHICLE_DIR, "truth vehicle")
    truth = load_dataclass(TruthVehicle, path)
    try:
        return scale_truth(truth, scale)
    except ParameterError as exc:
        raise ParameterError(f"{path}: {exc}") from None


__all__ = [
    "HYDRO_COEFFICIENTS",
    "MODELS",
    "SCALE_FACTOR_MAX",
    "PlantScale",
    "FossenHydro",
    "ParameterError",
    "PresteroHydro",
    "PropellerParams",
    "RudderParams",
    "TruthVehicle",
    "load_truth",
    "scalable_names",
    "scale_truth",
    "truth_names",
]
