"""JSON Schemas for MAVLink messages, built from pymavlink's generated message classes.

pymavlink's generated classes carry, per message: ``fieldnames`` (declaration order, the
order of ``to_dict()``), ``fieldtypes`` (C types, declaration order), ``ordered_fieldnames``,
``array_lengths`` and ``lengths`` (wire order: fields sorted by type size), ``orders``
(declaration index -> wire index), ``fieldunits_by_name``, ``fieldenums_by_name``,
``fielddisplays_by_name`` (``"bitmask"``), the class docstring (the message description) and
``unpacker`` (a ``struct.Struct`` over the full payload, extensions included). Field
descriptions are not kept at run time (the XML is not shipped), so a field's schema says its
C type, unit and enum instead.

The JSON form of a message (what the MCAP logger writes, see :mod:`gcs_tools.mavjson.codec`):

- one property per field in declaration order, all required, no others;
- integers as JSON integers (range of the C type); ``float``/``double`` as numbers, with NaN
  and +-inf written as ``null`` (JSON has no NaN; MAVLink uses NaN for "unset");
- numeric arrays (``float controls[16]``) as arrays of fixed length;
- ``char[N]`` as a string: the bytes up to the first NUL decoded as UTF-8, invalid bytes
  as U+FFFD (at most N characters).
"""

from __future__ import annotations

import inspect
import types
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import common as mavlink2

INT_RANGES = types.MappingProxyType({
    "int8_t": (-(2 ** 7), 2 ** 7 - 1),
    "uint8_t": (0, 2 ** 8 - 1),
    "int16_t": (-(2 ** 15), 2 ** 15 - 1),
    "uint16_t": (0, 2 ** 16 - 1),
    "int32_t": (-(2 ** 31), 2 ** 31 - 1),
    "uint32_t": (0, 2 ** 32 - 1),
    "int64_t": (-(2 ** 63), 2 ** 63 - 1),
    "uint64_t": (0, 2 ** 64 - 1),
})
FLOAT_TYPES = frozenset({"float", "double"})
ENUM_LISTING_MAX = 40
"""Enums with at most this many entries are listed in the field description."""

UNKNOWN_SCHEMA_NAME = "mavlink.UNKNOWN"


@dataclass(frozen=True)
class FieldLayout:
    """Where one MAVLink field lives in the payload and what it means.

    Attributes
    ----------
    name : str
        Field name as in the MAVLink XML (and pymavlink's ``to_dict``).
    c_type : str
        C type of one element: ``uint8_t`` ... ``uint64_t``, ``float``, ``double``, ``char``.
    array_length : int
        0 for a scalar, N for ``type name[N]``.
    item_offset : int
        Index of the field's first item in ``unpacker.unpack(payload)``.
    item_count : int
        Number of items it spans there (1 for scalars and ``char[N]``, N for numeric arrays).
    units : str
        Unit from the XML (``"m/s"``, ``"cdeg"``...), ``""`` if none.
    enum : str
        Name of the MAVLink enum the value belongs to, ``""`` if none.
    bitmask : bool
        True if the value is a bitmask of ``enum`` flags.
    """

    name: str
    c_type: str
    array_length: int
    item_offset: int
    item_count: int
    units: str = ""
    enum: str = ""
    bitmask: bool = False

    @property
    def is_string(self) -> bool:
        return self.c_type == "char"

    @property
    def is_float(self) -> bool:
        return self.c_type in FLOAT_TYPES


def message_class(name_or_id: str | int, dialect: types.ModuleType = mavlink2) -> type:
    """The pymavlink class of message ``name_or_id`` (``"ATTITUDE"`` or 30) in ``dialect``."""
    if isinstance(name_or_id, int):
        try:
            return dialect.mavlink_map[name_or_id]
        except KeyError:
            raise KeyError(f"message id {name_or_id} is not in dialect "
                           f"{dialect_name(dialect)}") from None
    for cls in dialect.mavlink_map.values():
        if cls.msgname == name_or_id:
            return cls
    raise KeyError(f"message {name_or_id!r} is not in dialect {dialect_name(dialect)}")


def dialect_name(dialect: types.ModuleType) -> str:
    """``"common"`` for ``pymavlink.dialects.v20.common``."""
    return dialect.__name__.rsplit(".", 1)[-1]


def schema_name(msg_cls: type) -> str:
    """MCAP schema name of a message class, e.g. ``"mavlink.common.ATTITUDE"``."""
    return f"mavlink.{dialect_name(inspect.getmodule(msg_cls))}.{msg_cls.msgname}"


def message_fields(msg_cls: type) -> tuple[FieldLayout, ...]:
    """Layout of every field of ``msg_cls`` in declaration order.

    Raises
    ------
    ValueError
        If pymavlink's metadata for the class is inconsistent (names the message and field).
    """
    wire_names = list(msg_cls.ordered_fieldnames)
    lengths = list(msg_cls.lengths)
    offsets = [sum(lengths[:w]) for w in range(len(lengths))]
    units = getattr(msg_cls, "fieldunits_by_name", {}) or {}
    enums = getattr(msg_cls, "fieldenums_by_name", {}) or {}
    displays = getattr(msg_cls, "fielddisplays_by_name", {}) or {}
    out = []
    for name, c_type in zip(msg_cls.fieldnames, msg_cls.fieldtypes, strict=True):
        try:
            w = wire_names.index(name)
        except ValueError:
            raise ValueError(f"{msg_cls.msgname}.{name}: not in ordered_fieldnames") from None
        if c_type not in INT_RANGES and c_type not in FLOAT_TYPES and c_type != "char":
            raise ValueError(f"{msg_cls.msgname}.{name}: unsupported C type {c_type!r}")
        out.append(FieldLayout(
            name=name, c_type=c_type, array_length=int(msg_cls.array_lengths[w]),
            item_offset=offsets[w], item_count=lengths[w], units=units.get(name, ""),
            enum=enums.get(name, ""), bitmask=displays.get(name) == "bitmask"))
    return tuple(out)


def _describe(field: FieldLayout, dialect: types.ModuleType) -> str:
    parts = [field.c_type + (f"[{field.array_length}]" if field.array_length else "")]
    if field.units:
        parts.append(f"unit {field.units}")
    if field.enum:
        kind = "bitmask of" if field.bitmask else "enum"
        entries = dialect.enums.get(field.enum, {})
        listed = [f"{v} {e.name}" for v, e in sorted(entries.items())
                  if not e.name.endswith("_ENUM_END")]
        text = f"{kind} {field.enum}"
        if 0 < len(listed) <= ENUM_LISTING_MAX:
            text += " (" + ", ".join(listed) + ")"
        parts.append(text)
    if field.is_float:
        parts.append("NaN/inf written as null")
    return "; ".join(parts)


def _element_schema(field: FieldLayout) -> dict[str, Any]:
    if field.is_float:
        return {"type": ["number", "null"]}
    lo, hi = INT_RANGES[field.c_type]
    return {"type": "integer", "minimum": lo, "maximum": hi}


def field_schema(field: FieldLayout, dialect: types.ModuleType = mavlink2) -> dict[str, Any]:
    """JSON Schema of one field (see the module docstring for the JSON form)."""
    if field.is_string:
        schema: dict[str, Any] = {"type": "string", "maxLength": max(field.array_length, 1)}
    elif field.array_length:
        schema = {"type": "array", "items": _element_schema(field),
                  "minItems": field.array_length, "maxItems": field.array_length}
    else:
        schema = _element_schema(field)
    schema["description"] = _describe(field, dialect)
    if field.units:
        schema["x-mavlink-units"] = field.units
    if field.enum:
        schema["x-mavlink-enum"] = field.enum
        if field.bitmask:
            schema["x-mavlink-bitmask"] = True
    return schema


def message_schema(msg_cls: type) -> dict[str, Any]:
    """JSON Schema (draft 2020-12 keywords) of the JSON form of ``msg_cls``.

    Parameters
    ----------
    msg_cls : type
        A pymavlink message class, e.g. ``MAVLink_attitude_message``.

    Returns
    -------
    dict
        ``{"title": "mavlink.common.ATTITUDE", "type": "object", "properties": ...}``;
        ``x-mavlink-id`` and ``x-mavlink-crc-extra`` identify the definition.
    """
    dialect = inspect.getmodule(msg_cls)
    fields = message_fields(msg_cls)
    description = inspect.cleandoc(msg_cls.__doc__ or "").replace("\n", " ")
    return {
        "title": schema_name(msg_cls),
        "description": description,
        "type": "object",
        "properties": {f.name: field_schema(f, dialect) for f in fields},
        "required": [f.name for f in fields],
        "additionalProperties": False,
        "x-mavlink-id": int(msg_cls.id),
        "x-mavlink-crc-extra": int(msg_cls.crc_extra),
    }


def unknown_message_schema() -> dict[str, Any]:
    """Schema of a frame whose message id the dialect does not define (CRC not checkable)."""
    return {
        "title": UNKNOWN_SCHEMA_NAME,
        "description": "A MAVLink frame with a message id unknown to the logger's dialect; "
                       "its CRC could not be checked (no CRC_EXTRA).",
        "type": "object",
        "properties": {
            "msgid": {"type": "integer", "minimum": 0, "maximum": 2 ** 24 - 1},
            "payload_hex": {"type": "string", "description": "payload bytes as hex"},
        },
        "required": ["msgid", "payload_hex"],
        "additionalProperties": False,
    }
