"""Loading frozen parameter dataclasses from YAML, with errors that name file and field.

Every parameter set in the project (vehicle, gains, sim settings) is a frozen dataclass whose
``__post_init__`` validates physical and mathematical constraints and raises
:class:`ParameterError` naming the offending field. :func:`from_mapping` adds the checks that
belong to the file format (unknown or missing keys, wrong types, NaN/inf) and prefixes the
source (file name) to every message.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any, TypeVar

import yaml

T = TypeVar("T")


class ParameterError(ValueError):
    """A parameter file or value is invalid. The message names the source and the field."""


def fail(field: str, expected: str, got: Any) -> typing.NoReturn:
    """Raise a :class:`ParameterError` for ``field`` saying what was expected and what came."""
    raise ParameterError(f"field '{field}': expected {expected}, got {got!r}")


def require_finite(obj: Any, *names: str) -> None:
    """Check that the named float fields of ``obj`` are finite numbers."""
    for name in names:
        value = getattr(obj, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            fail(name, "a number", value)
        if not math.isfinite(value):
            fail(name, "a finite number", value)


def require_positive(obj: Any, *names: str) -> None:
    """Check that the named fields of ``obj`` are finite and > 0."""
    require_finite(obj, *names)
    for name in names:
        if getattr(obj, name) <= 0:
            fail(name, "a value > 0", getattr(obj, name))


def require_odd_ratio(obj: Any, q_name: str, p_name: str) -> None:
    """Check the terminal exponent q/p: p and q positive odd integers with q < p."""
    for name in (q_name, p_name):
        value = getattr(obj, name)
        if isinstance(value, bool) or not isinstance(value, int) or value <= 0 or value % 2 == 0:
            fail(name, "a positive odd integer", value)
    if getattr(obj, q_name) >= getattr(obj, p_name):
        fail(q_name, f"{q_name} < {p_name} (q/p < 1)",
             f"{getattr(obj, q_name)} >= {getattr(obj, p_name)}")


def _field_types(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _coerce(name: str, value: Any, hint: Any) -> Any:
    """Check a YAML value against a dataclass field type (float, int, str, Optional, nested)."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(hint)
        if value is None and type(None) in args:
            return None
        (inner,) = [a for a in args if a is not type(None)]
        return _coerce(name, value, inner)
    if dataclasses.is_dataclass(hint):
        cls = typing.cast(type, hint)  # a field's type hint: the class, never an instance
        if not isinstance(value, Mapping):
            fail(name, f"a mapping of {cls.__name__} fields", value)
        return from_mapping(cls, value, prefix=f"{name}.")
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            fail(name, "a number", value)
        if not math.isfinite(value):
            fail(name, "a finite number", value)
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            fail(name, "an integer", value)
        return value
    if hint is str:
        if not isinstance(value, str):
            fail(name, "a string", value)
        return value
    if hint is bool:
        if not isinstance(value, bool):
            fail(name, "true or false", value)
        return value
    return value


def from_mapping(cls: type[T], data: Mapping[str, Any], prefix: str = "") -> T:
    """Build the frozen dataclass ``cls`` from a mapping, checking keys and types.

    Unknown keys and missing required keys are errors; fields with defaults may be omitted.
    Nested dataclass fields take nested mappings. Validation in ``cls.__post_init__`` runs
    on construction; its error is re-raised with the nested prefix.
    """
    hints = _field_types(cls)
    fields = {f.name: f for f in dataclasses.fields(typing.cast(Any, cls)) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ParameterError(
            f"field '{prefix}{unknown[0]}': unknown field; expected one of {sorted(fields)}"
        )
    kwargs: dict[str, Any] = {}
    for name, f in fields.items():
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ParameterError(f"field '{prefix}{name}': missing (required)")
            continue
        kwargs[name] = _coerce(prefix + name, data[name], hints[name])
    try:
        return cls(**kwargs)
    except ParameterError as exc:
        msg = str(exc)
        if prefix and msg.startswith("field '"):
            msg = "field '" + prefix + msg[len("field '"):]
        raise ParameterError(msg) from None


def load_yaml_mapping(path: Path) -> Mapping[str, Any]:
    """Read a YAML file that must hold a mapping; errors name the file (and line if known)."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read: {exc.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        raise ParameterError(f"{path}:{where} invalid YAML: {exc}") from None
    if not isinstance(data, Mapping):
        raise ParameterError(f"{path}: expected a mapping of fields, got {type(data).__name__}")
    return data


def load_dataclass(cls: type[T], path: Path, section: str | None = None) -> T:
    """Load ``cls`` from the YAML file ``path`` (optionally from one top-level section)."""
    data = load_yaml_mapping(path)
    if section is not None:
        data = data.get(section, {})
    try:
        return from_mapping(cls, data)
    except ParameterError as exc:
        raise ParameterError(f"{path}: {exc}") from None


def shipped_names(package: str, folder: str) -> list[str]:
    """Stems of the ``*.yaml`` files shipped in ``package``'s ``folder`` (vehicle sets)."""
    base = resources.files(package) / folder
    return sorted(p.name[:-5] for p in base.iterdir() if p.name.endswith(".yaml"))


def shipped_path(name_or_path: str | Path, package: str, folder: str, what: str) -> Path:
    """A YAML file path as given, or the shipped file of that name.

    Raises
    ------
    ParameterError
        Neither exists; the message lists the shipped names.
    """
    path = Path(name_or_path)
    if path.is_file():
        return path
    base = resources.files(package) / folder / f"{name_or_path}.yaml"
    if not base.is_file():
        raise ParameterError(f"{name_or_path}: no such {what} file; shipped: "
                             f"{shipped_names(package, folder)}")
    return Path(str(base))
