"""The campaign spec (YAML) and the runs it stands for.

A spec names ``auv-experiment`` options by their long names with dashes as ``_``
(``position_sigma`` is ``--position-sigma``); a new option of ``auv-experiment`` is a spec
key with no change here. Keys::

    name: example                  # letters, digits, . _ -, at most 64
    seed: 20261222                 # campaign seed, 0 <= seed < 2**63
    base: {OPTION: VALUE}          # the same in every run
    sweep: {OPTION: [VALUE, ...]}  # a grid: every combination is a condition
    random: {OPTION: DISTRIBUTION} # drawn per run
    samples: 250                   # random draws per condition (default 1)
    common_random_numbers: true    # the same draws for every condition (default true)
    description: free text         # optional

A VALUE is what the option takes: a number or a string, a list for an option of several
values (``current: [0.3, 90]``), a mapping ``{NAME: FACTOR}`` for ``plant_scale``. A
DISTRIBUTION is ``{uniform: [LOW, HIGH]}``, ``{normal: [MEAN, SIGMA]}`` or
``{choice: [VALUE, ...]}``; an option of several values takes a mapping of its components
by the names of its metavar, each a distribution or a constant
(``current: {speed: {uniform: [0, 0.5]}, direction: {uniform: [0, 360]}}``);
``plant_scale`` takes a mapping of coefficient names to distributions, or
``{relative_uniform: R}`` alone for every hydrodynamic coefficient of the truth model
(:data:`sim.truth.HYDRO_COEFFICIENTS`), each factor uniform in [1 - R, 1 + R].

Runs: condition ``c`` (grid order, the first sweep key slowest), sample ``s``, index
``c * samples + s``. Every run has its own seed, ``SeedSequence(seed, spawn_key=(i,))``
with ``i`` its index, or its sample under common random numbers (the draws of a run then
depend on its sample, not its condition). Each drawn variable has its own stream of that
seed, so adding a variable changes no other's draws. The options ending in ``_seed``
(``sensor_seed``, ``current_seed``) that the spec does not set are drawn the same way.
A run's key is a hash of its fully resolved ``auv-experiment`` argument list.

Bounds: at most :data:`MAX_SAMPLES` samples, :data:`MAX_SWEEP_VALUES` values per sweep key,
:data:`MAX_CONDITIONS` conditions and :data:`MAX_RUNS` runs in all; a spec file of at
most :data:`MAX_SPEC_BYTES` bytes.
"""

from __future__ import annotations

import argparse
import functools
import hashlib
import itertools
import json
import math
import re
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.validation import ParameterError, load_yaml_mapping
from experiments.cli import build_parser, parse_argv
from sim.truth import HYDRO_COEFFICIENTS, load_truth, scalable_names, scale_truth, truth_names

MAX_SAMPLES = 100_000
MAX_SWEEP_VALUES = 1_000
MAX_CONDITIONS = 10_000
MAX_RUNS = 100_000
MAX_SPEC_BYTES = 1_000_000
SEED_MAX = 2**63
NAME_RE = re.compile(r"[A-Za-z0-9_.-]{1,64}")
TOP_KEYS = ("name", "seed", "base", "sweep", "random", "samples", "common_random_numbers",
            "description")
EXCLUDED = ("help", "csv", "plots", "json", "reproduce")
"""auv-experiment options that are not part of a run's case (outputs, other modes)."""
DISTRIBUTIONS = ("uniform", "normal", "choice")
SCALE_OPTION = "plant_scale"


def _fail(field: str, expected: str, got: Any) -> ParameterError:
    return ParameterError(f"field '{field}': expected {expected}, got {got!r}")


@functools.cache
def options() -> dict[str, argparse.Action]:
    """The ``auv-experiment`` options a spec may set, by destination name (not to be
    changed: one mapping for the process)."""
    out = {}
    for action in build_parser()._actions:
        longs = [o for o in action.option_strings if o.startswith("--")]
        if longs and action.dest not in EXCLUDED:
            out[action.dest] = action
    return out


def components(action: argparse.Action) -> tuple[tuple[str, ...], ...]:
    """Names of the values of an option of several values, from its metavar
    (``SPEED_M_S`` answers to ``speed_m_s`` and ``speed``)."""
    metavar = action.metavar if isinstance(action.metavar, tuple) else ()
    return tuple((m.lower(), m.lower().split("_")[0]) for m in metavar)


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return repr(value)     # round-trips exactly through float()
    return str(value)


def tokens(action: argparse.Action, value: Any) -> list[str]:
    """The argument-list tokens that give ``action`` the JSON ``value`` (None: none)."""
    opt = [o for o in action.option_strings if o.startswith("--")][0]
    if value is None:
        return []
    if isinstance(action, argparse._AppendAction):
        return [t for name, f in value.items() for t in (opt, f"{name}={_fmt(f)}")]
    if isinstance(action.nargs, int):
        return [opt, *(_fmt(v) for v in value)]
    text = _fmt(value)
    return [f"{opt}={text}"] if text.startswith("-") else [opt, text]


def _check_constant(field: str, action: argparse.Action, value: Any) -> Any:
    """``value`` as the JSON form of a constant of ``action``, checked by argparse."""
    if isinstance(action, argparse._AppendAction):
        if not isinstance(value, Mapping) or not value:
            raise _fail(field, "a mapping {NAME: FACTOR}", value)
        value = dict(value)
    elif isinstance(action.nargs, int):
        if isinstance(value, Mapping):
            value = _component_list(field, action, value, constant_only=True)
        if not isinstance(value, list) or len(value) != action.nargs:
            raise _fail(field, f"a list of {action.nargs} values "
                               f"({', '.join(c[0] for c in components(action))})", value)
    elif isinstance(value, (list, dict)) or value is None:
        raise _fail(field, "a single value", value)
    try:
        parse_argv(tokens(action, value))
    except ParameterError as exc:
        raise _fail(field, f"a value of {action.option_strings[-1]} ({exc})", value) from None
    return value


def _component_list(field: str, action: argparse.Action, value: Mapping,
                    constant_only: bool = False) -> list[Any]:
    names = components(action)
    known = {n for pair in names for n in pair}
    for k in value:
        if k not in known:
            raise _fail(f"{field}.{k}", f"a component of {action.option_strings[-1]}: "
                                        f"{[p[0] for p in names]}", k)
    out = []
    for full, short in names:
        given = [k for k in (full, short) if k in value]
        if len(given) != 1:
            raise _fail(f"{field}.{short}", "the component given once", value)
        v = value[given[0]]
        if constant_only and isinstance(v, Mapping):
            raise _fail(f"{field}.{short}", "a constant (distributions belong in random)", v)
        out.append(v)
    return out


@dataclass(frozen=True)
class Distribution:
    """One drawn variable: ``kind`` (uniform, normal, choice, relative_uniform), its
    parameters, and the spec field it came from."""

    kind: str
    params: tuple[Any, ...]
    field: str

    def draw(self, rng: np.random.Generator) -> Any:
        if self.kind == "uniform":
            return float(rng.uniform(self.params[0], self.params[1]))
        if self.kind == "normal":
            return float(rng.normal(self.params[0], self.params[1]))
        if self.kind == "relative_uniform":
            return float(rng.uniform(1.0 - self.params[0], 1.0 + self.params[0]))
        return self.params[int(rng.integers(len(self.params)))]

    @property
    def low(self) -> Any:
        """A representative value (for checking the option takes it)."""
        if self.kind == "relative_uniform":
            return 1.0
        return self.params[0]


def _number(field: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise _fail(field, "a finite number", v)
    return float(v)


def parse_distribution(field: str, value: Any, relative: bool = False) -> Distribution | None:
    """A distribution mapping, or None if ``value`` is a constant (not a one-key mapping
    naming a distribution)."""
    kinds = DISTRIBUTIONS + (("relative_uniform",) if relative else ())
    if not isinstance(value, Mapping) or len(value) != 1 or next(iter(value)) not in kinds:
        return None
    kind, p = next(iter(value.items()))
    where = f"{field}.{kind}"
    if kind == "relative_uniform":
        r = _number(where, p)
        if not 0.0 <= r < 1.0:
            raise _fail(where, "a relative half-width in [0, 1)", p)
        return Distribution(kind, (r,), field)
    if not isinstance(p, list) or not p:
        raise _fail(where, "a list", p)
    if kind == "choice":
        if len(p) > MAX_SWEEP_VALUES:
            raise _fail(where, f"at most {MAX_SWEEP_VALUES} choices", len(p))
        return Distribution(kind, tuple(p), field)
    if len(p) != 2:
        raise _fail(where, "two numbers [LOW, HIGH]" if kind == "uniform" else
                    "two numbers [MEAN, SIGMA]", p)
    a, b = _number(f"{where}[0]", p[0]), _number(f"{where}[1]", p[1])
    if kind == "uniform" and not a <= b:
        raise _fail(where, "LOW <= HIGH", p)
    if kind == "normal" and b < 0:
        raise _fail(f"{where}[1]", "a standard deviation >= 0", b)
    return Distribution(kind, (a, b), field)


@dataclass(frozen=True)
class Run:
    """One run of a campaign: its place, seed, key and ``auv-experiment`` arguments.

    ``options``: every option the spec sets, resolved (JSON values); ``drawn``: the drawn
    values by variable (``current.speed``, ``plant_scale.N_uudr_kg``, ``sensor_seed``).
    """

    index: int
    condition: int
    sample: int
    seed: int
    key: str
    label: str
    options: dict[str, Any]
    drawn: dict[str, Any]
    argv: tuple[str, ...]


@dataclass(frozen=True)
class Spec:
    """A validated campaign spec (see the module docstring); ``data`` is the mapping as
    read, the spec's identity (:attr:`digest`)."""

    name: str
    seed: int
    base: dict[str, Any]
    sweep: dict[str, list[Any]]
    random: dict[str, Any]
    samples: int
    common_random_numbers: bool
    data: dict[str, Any]

    @property
    def n_conditions(self) -> int:
        return math.prod(len(v) for v in self.sweep.values())

    @property
    def n_runs(self) -> int:
        return self.n_conditions * self.samples

    @property
    def digest(self) -> str:
        """SHA-256 of the spec's canonical JSON."""
        return hashlib.sha256(canonical(self.data).encode()).hexdigest()

    def conditions(self) -> list[dict[str, Any]]:
        """The sweep's combinations, grid order (the first key slowest)."""
        keys = list(self.sweep)
        return [dict(zip(keys, combo, strict=True))
                for combo in itertools.product(*(self.sweep[k] for k in keys))]

    def runs(self) -> list[Run]:
        """Every run, by index."""
        acts = options()
        order = list(acts)
        out = []
        for c, cond in enumerate(self.conditions()):
            label = ", ".join(f"{k}={_label(v)}" for k, v in cond.items()) or "all"
            fixed = {**self.base, **cond}
            for s in range(self.samples):
                index = c * self.samples + s
                seed = run_seed(self.seed, s if self.common_random_numbers else index)
                drawn = draw(self.random, fixed, seed)
                for dest in order:
                    if dest.endswith("_seed") and dest not in fixed and dest not in drawn:
                        drawn[dest] = stream_seed(seed, dest)
                resolved = {**fixed, **_assemble(drawn, acts)}
                resolved = {d: resolved[d] for d in order if d in resolved}
                argv = tuple(t for d, v in resolved.items() for t in tokens(acts[d], v))
                out.append(Run(index, c, s, seed, run_key(argv), label, resolved, drawn,
                               argv))
        first: dict[str, int] = {}
        for r in out:
            if r.key in first:
                raise ParameterError(f"runs {first[r.key]} and {r.index} resolve to the same "
                                     f"case ({' '.join(r.argv)}): a repeated sweep value?")
            first[r.key] = r.index
        return out


def canonical(data: Any) -> str:
    """Canonical JSON (sorted keys, no spaces)."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"))


def run_key(argv: tuple[str, ...] | list[str]) -> str:
    """A run's key: the first 16 hex digits of the SHA-256 of its argument list."""
    return hashlib.sha256(canonical(list(argv)).encode()).hexdigest()[:16]


def run_seed(campaign_seed: int, index: int) -> int:
    """The seed (0 <= seed < 2**63) of run or sample ``index``:
    ``SeedSequence(campaign_seed, spawn_key=(index,))``."""
    ss = np.random.SeedSequence(campaign_seed, spawn_key=(index,))
    return int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))


def stream(seed: int, variable: str) -> np.random.Generator:
    """The generator of one drawn variable of a run (its own stream of the run's seed)."""
    return np.random.default_rng(np.random.SeedSequence(
        seed, spawn_key=(zlib.crc32(variable.encode()),)))


def stream_seed(seed: int, variable: str) -> int:
    """A 32-bit seed for an option ending in ``_seed``, from its own stream."""
    return int(stream(seed, variable).integers(2**31))


def _label(v: Any) -> str:
    if isinstance(v, Mapping):
        return ";".join(f"{k}:{_fmt(x)}" for k, x in v.items())
    if isinstance(v, list):
        return " ".join(_fmt(x) for x in v)
    return _fmt(v)


def draw(random: dict[str, Any], fixed: dict[str, Any], seed: int) -> dict[str, Any]:
    """The drawn values of one run, by variable (``option`` or ``option.component``)."""
    out: dict[str, Any] = {}
    for dest, spec in random.items():
        if isinstance(spec, Distribution):
            out[dest] = spec.draw(stream(seed, dest))
        elif dest == SCALE_OPTION and isinstance(spec, RelativeAll):
            for name in spec.names_for(fixed):
                var = f"{dest}.{name}"
                out[var] = spec.dist.draw(stream(seed, var))
        else:
            for comp, d in spec.items():
                var = f"{dest}.{comp}"
                out[var] = d.draw(stream(seed, var)) if isinstance(d, Distribution) else d
    return out


def _assemble(drawn: dict[str, Any], acts: dict[str, argparse.Action]) -> dict[str, Any]:
    """Option values from drawn variables (components back into lists and mappings)."""
    out: dict[str, Any] = {}
    parts: dict[str, dict[str, Any]] = {}
    for var, v in drawn.items():
        dest, _, comp = var.partition(".")
        if comp:
            parts.setdefault(dest, {})[comp] = v
        else:
            out[dest] = v
    for dest, comps in parts.items():
        if dest == SCALE_OPTION:
            out[dest] = comps
        else:
            out[dest] = [comps[c[1]] for c in components(acts[dest])]
    return out


@dataclass(frozen=True)
class RelativeAll:
    """``plant_scale: {relative_uniform: R}``: every hydrodynamic coefficient of the run's
    truth model."""

    dist: Distribution

    @staticmethod
    def plant_of(fixed: dict[str, Any]) -> str:
        return str(fixed.get("plant") or fixed.get("vehicle") or
                   options()["vehicle"].default)

    def names_for(self, fixed: dict[str, Any]) -> tuple[str, ...]:
        return _hydro_names(self.plant_of(fixed))


@functools.cache
def _hydro_names(plant: str) -> tuple[str, ...]:
    return HYDRO_COEFFICIENTS[load_truth(plant).model]


def _check_scale_names(field: str, entry: dict[str, Any], plants: set[str]) -> None:
    """Every name of ``entry`` (name -> factor or distribution) is a coefficient of every
    plant, and the constant factors and the ends of uniform ranges are accepted."""
    for plant in sorted(plants):
        if plant not in truth_names() and not Path(plant).is_file():
            raise _fail(field, f"a truth-model plant (one of {truth_names()}) to scale",
                        plant)
        truth = load_truth(plant)
        known = scalable_names(truth)
        for name, v in entry.items():
            if name not in known:
                raise _fail(f"{field}.{name}", f"a coefficient of {plant}: {list(known)}",
                            name)
            ends = ([v] if not isinstance(v, Distribution) else
                    list(v.params) if v.kind == "uniform" else
                    [1.0 - v.params[0], 1.0 + v.params[0]] if v.kind == "relative_uniform"
                    else [])
            for f in ends:
                try:
                    scale_truth(truth, ((name, f),))
                except ParameterError as exc:
                    raise _fail(f"{field}.{name}", f"a factor the model takes ({exc})",
                                f) from None


def _random_entry(field: str, action: argparse.Action, dest: str, value: Any) -> Any:
    d = parse_distribution(field, value, relative=dest == SCALE_OPTION)
    if d is not None:
        if d.kind == "relative_uniform":
            return RelativeAll(d)
        if isinstance(action.nargs, int) or isinstance(action, argparse._AppendAction):
            raise _fail(field, "a mapping of components to distributions", value)
        for v in (d.params if d.kind == "choice" else (d.low,)):
            _check_constant(field, action, v)
        return d
    if not isinstance(value, Mapping):
        raise _fail(field, f"a distribution {{one of {list(DISTRIBUTIONS)}: ...}}", value)
    if dest == SCALE_OPTION:
        comps = {}
        for name, v in value.items():
            dist = parse_distribution(f"{field}.{name}", v, relative=True)
            comps[str(name)] = dist if dist is not None else v
            _check_constant(f"{field}.{name}", action,
                            {name: dist.low if dist is not None else v})
        return comps
    if not isinstance(action.nargs, int):
        raise _fail(field, f"a distribution {{one of {list(DISTRIBUTIONS)}: ...}}", value)
    given = _component_list(field, action, value)
    comps = {}
    for (_, short), v in zip(components(action), given, strict=True):
        dist = parse_distribution(f"{field}.{short}", v)
        comps[short] = dist if dist is not None else v
    _check_constant(field, action, [c.low if isinstance(c, Distribution) else c
                                    for c in comps.values()])
    return comps


def parse_spec(data: Any, source: str = "spec") -> Spec:
    """Validate a spec mapping. Raises ParameterError naming ``source`` and the field, what
    was expected and what was found."""
    try:
        return _parse(data)
    except ParameterError as exc:
        raise ParameterError(f"{source}: {exc}") from None


def _section(data: Mapping, key: str) -> dict[str, Any]:
    v = data.get(key, {})
    if v is None:
        return {}
    if not isinstance(v, Mapping):
        raise _fail(key, "a mapping of auv-experiment options", v)
    return dict(v)


def _parse(data: Any) -> Spec:
    if not isinstance(data, Mapping):
        raise ParameterError(f"expected a mapping of campaign fields, got {data!r}")
    try:
        canonical(data)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"expected plain YAML values (numbers, strings, lists, "
                             f"mappings): {exc}") from None
    unknown = [k for k in data if k not in TOP_KEYS]
    if unknown:
        raise _fail(str(unknown[0]), f"one of {list(TOP_KEYS)}", unknown[0])
    name = data.get("name")
    if not isinstance(name, str) or not NAME_RE.fullmatch(name):
        raise _fail("name", "1-64 letters, digits, '.', '_' or '-'", name)
    seed = data.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < SEED_MAX:
        raise _fail("seed", "an integer in [0, 2**63)", seed)
    samples = data.get("samples", 1)
    if isinstance(samples, bool) or not isinstance(samples, int) \
            or not 1 <= samples <= MAX_SAMPLES:
        raise _fail("samples", f"an integer in [1, {MAX_SAMPLES}]", samples)
    crn = data.get("common_random_numbers", True)
    if not isinstance(crn, bool):
        raise _fail("common_random_numbers", "true or false", crn)
    if not isinstance(data.get("description", ""), str):
        raise _fail("description", "a string", data.get("description"))
    acts = options()
    sections = {k: _section(data, k) for k in ("base", "sweep", "random")}
    seen: dict[str, str] = {}
    for sec, entries in sections.items():
        for dest in entries:
            field = f"{sec}.{dest}"
            if dest not in acts:
                hint = " (an output or another mode)" if dest in EXCLUDED else ""
                raise _fail(field, "an auv-experiment option by its long name with dashes "
                                   f"as _{hint}: {sorted(acts)}", dest)
            if dest in seen:
                raise _fail(field, f"an option set in one place (also in {seen[dest]})",
                            dest)
            seen[dest] = sec
    base = {d: _check_constant(f"base.{d}", acts[d], v) for d, v in sections["base"].items()}
    sweep: dict[str, list[Any]] = {}
    for dest, values in sections["sweep"].items():
        if not isinstance(values, list) or not values:
            raise _fail(f"sweep.{dest}", "a non-empty list of values", values)
        if len(values) > MAX_SWEEP_VALUES:
            raise _fail(f"sweep.{dest}", f"at most {MAX_SWEEP_VALUES} values", len(values))
        sweep[dest] = [_check_constant(f"sweep.{dest}[{i}]", acts[dest], v)
                       for i, v in enumerate(values)]
        for i, v in enumerate(sweep[dest]):
            if v in sweep[dest][:i]:
                raise _fail(f"sweep.{dest}[{i}]", "values different from each other (a "
                            f"repeated value repeats runs; also at [{sweep[dest].index(v)}])",
                            v)
    random = {d: _random_entry(f"random.{d}", acts[d], d, v)
              for d, v in sections["random"].items()}
    spec = Spec(name, seed, base, sweep, random, samples, crn, json.loads(canonical(data)))
    if spec.n_conditions > MAX_CONDITIONS:
        raise _fail("sweep", f"at most {MAX_CONDITIONS} conditions", spec.n_conditions)
    if spec.n_runs > MAX_RUNS:
        raise _fail("samples", f"at most {MAX_RUNS} runs in all (conditions x samples)",
                    spec.n_runs)
    _check_scales(spec)
    return spec


def _check_scales(spec: Spec) -> None:
    """Every plant_scale name is a coefficient of every plant it is applied to."""
    plants = {RelativeAll.plant_of({**spec.base, **c}) for c in spec.conditions()}
    base, random = spec.base.get(SCALE_OPTION), spec.random.get(SCALE_OPTION)
    if base:
        _check_scale_names(f"base.{SCALE_OPTION}", base, plants)
    if isinstance(random, RelativeAll):
        for plant in plants:
            _check_scale_names(f"random.{SCALE_OPTION}",
                               dict.fromkeys(_hydro_names_checked(plant), random.dist),
                               {plant})
    elif random:
        _check_scale_names(f"random.{SCALE_OPTION}", random, plants)
    for i, v in enumerate(spec.sweep.get(SCALE_OPTION, [])):
        _check_scale_names(f"sweep.{SCALE_OPTION}[{i}]", v, plants)


def _hydro_names_checked(plant: str) -> tuple[str, ...]:
    if plant not in truth_names() and not Path(plant).is_file():
        raise _fail(f"random.{SCALE_OPTION}",
                    f"a truth-model plant (one of {truth_names()}) to scale", plant)
    return _hydro_names(plant)


def load_spec(path: Path) -> Spec:
    """Read and validate a spec file of at most :data:`MAX_SPEC_BYTES` (errors name the
    file and the field)."""
    try:
        size = Path(path).stat().st_size
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read: {exc.strerror}") from None
    if size > MAX_SPEC_BYTES:
        raise ParameterError(f"{path}: expected a spec of at most {MAX_SPEC_BYTES} bytes, "
                             f"got {size}")
    return parse_spec(load_yaml_mapping(Path(path)), str(path))


def spec_difference(old: Any, new: Any, path: str = "") -> list[str]:
    """Where two spec mappings differ, as ``field: OLD -> NEW`` lines."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in list(old) + [k for k in new if k not in old]:
            sub = f"{path}.{k}" if path else str(k)
            if k not in new:
                out.append(f"{sub}: {old[k]!r} -> (absent)")
            elif k not in old:
                out.append(f"{sub}: (absent) -> {new[k]!r}")
            else:
                out += spec_difference(old[k], new[k], sub)
        return out
    return [] if old == new else [f"{path or '(spec)'}: {old!r} -> {new!r}"]
