"""Typed, range-checked parameter dataclasses (no rclpy).

A parameter set is a frozen dataclass whose fields are made with
:func:`param` (a leaf with a default, a range, a unit and a description) or
with :func:`group` (a nested parameter dataclass). The same metadata serves
three purposes:

* :func:`check` validates an instance and raises :class:`ParameterError`
  naming the dotted parameter and its range; classes made with
  :func:`parameter_set` run it when an instance is made, then their own
  ``validate()`` for cross-parameter rules;
* :func:`describe` lists the leaves with their dotted ROS names, so a node can
  declare each with a descriptor and range;
* :func:`build` makes an instance from a flat ``{dotted name: value}`` map,
  as read from ROS parameters or a YAML file (:func:`dotted`), and
  :func:`flatten` gives an instance's map back.

Outside its instance a parameter set has two forms: the flat map of dotted
names (what rcl makes of a params file, what ``node.parameter=value``
overrides and :func:`build` take) and the nested mappings of a params file
(:func:`as_tree`; :func:`dotted` reads them back).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

_META = "hyst_param"


class ParameterError(ValueError):
    """A parameter value is invalid; the message names it and its range."""


@dataclass(frozen=True)
class ParamInfo:
    """Description of one leaf parameter.

    Attributes
    ----------
    name : str
        Dotted name, e.g. ``amplifier.bandwidth_hz``.
    default : bool | int | float | str | tuple
        Default value; its type is the parameter's type.
    low, high : float or None
        Inclusive numeric range (numbers and number sequences).
    unit : str
        SI unit of the value, empty when dimensionless.
    doc : str
        One-line description.
    choices : tuple of str
        Allowed values of a string parameter (empty: any string).
    read_only : bool
        Set once, at start: a node rejects a runtime change (its value is
        used only when the node starts).
    """

    name: str
    default: Any
    low: float | None
    high: float | None
    unit: str
    doc: str
    choices: tuple[str, ...]
    read_only: bool = False

    def range_text(self) -> str:
        """Human-readable range, e.g. ``[0, 10] V`` or ``one of {a, b}``."""
        if self.choices:
            return "one of {" + ", ".join(self.choices) + "}"
        if isinstance(self.default, bool):
            return "true or false"
        if isinstance(self.default, str):
            return "any text"
        if self.low is None and self.high is None:
            return "any number"
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        unit = f" {self.unit}" if self.unit else ""
        return f"[{lo}, {hi}]{unit}"


def parameter_set(cls: type | None = None, *, prefix: str = "") -> Any:
    """Class decorator: a frozen dataclass whose instances check themselves.

    Making an instance checks every leaf's type and range (:func:`check`),
    then calls the class's ``validate()`` method, if it has one, for rules
    that tie several parameters together (raise :class:`ParameterError`
    naming them).

    Parameters
    ----------
    cls : type
        The class body, made of :func:`param` and :func:`group` fields.
    prefix : str, optional
        Dotted prefix of the names in error messages, for a set that is
        always declared under one (``bench`` for ``bench.*``).
    """
    def wrap(c: type) -> type:
        def __post_init__(self) -> None:
            check(self, prefix)
            validate = getattr(self, "validate", None)
            if validate is not None:
                validate()

        c.__post_init__ = __post_init__
        return dataclass(frozen=True)(c)

    return wrap if cls is None else wrap(cls)


def param(default: Any, doc: str, unit: str = "", low: float | None = None,
          high: float | None = None, choices: Sequence[str] = (), read_only: bool = False
          ) -> Any:
    """Declare a leaf parameter field.

    Parameters
    ----------
    default : bool, int, float, str or tuple of float
        Default value. A tuple declares a numeric array parameter.
    doc : str
        One-line description.
    unit : str, optional
        SI unit.
    low, high : float, optional
        Inclusive bounds, applied to every element of an array parameter.
    choices : sequence of str, optional
        Allowed values of a string parameter.
    read_only : bool, optional
        The value is read once, at start; a runtime change is rejected
        (``ParameterDescriptor.read_only``).
    """
    meta = {_META: dict(doc=doc, unit=unit, low=low, high=high,
                        choices=tuple(choices), read_only=read_only)}
    return dataclasses.field(default=default, metadata=meta)


def preset(base: type, *, docs: Mapping[str, str] | None = None,
           units: Mapping[str, str] | None = None,
           limits: Mapping[str, tuple[float, float]] | None = None,
           **defaults: Any) -> Callable[[type], type]:
    """Class decorator: a plant's copy of the parameter set ``base`` with its own values.

    The decorated class (a subclass of ``base``, its body a docstring) gets
    every leaf field of ``base`` with the same type, description, unit,
    range, choices and read-only flag, except where the plant gives its own;
    it is then a :func:`parameter_set`. One declaration of the fields, a
    default per plant (``preisach_preset``, ``ja_preset``).

    Parameters
    ----------
    base : type
        A :func:`parameter_set` of leaf fields only.
    docs, units : mapping of str to str, optional
        Field name -> the plant's description / unit.
    limits : mapping of str to (float, float), optional
        Field name -> ``(low, high)``: a range of the plant's own.
    **defaults
        Field name -> the plant's default.

    Raises
    ------
    TypeError
        When a name is no field of ``base``, or the class no subclass of it.
    """
    infos = {i.name: i for i in describe(base)}
    given = set(defaults) | set(docs or {}) | set(units or {}) | set(limits or {})
    unknown = sorted(given - set(infos))
    if unknown:
        raise TypeError(f"no field {', '.join(unknown)} in {base.__name__}")
    annotations = {k: v for c in reversed(base.__mro__)
                   for k, v in c.__dict__.get("__annotations__", {}).items()}

    def wrap(cls: type) -> type:
        if not issubclass(cls, base):
            raise TypeError(f"{cls.__name__} is no {base.__name__}")
        own = dict(cls.__dict__.get("__annotations__", {}))
        for name, i in infos.items():
            low, high = (limits or {}).get(name, (i.low, i.high))
            setattr(cls, name, param(defaults.get(name, i.default), (docs or {}).get(name, i.doc),
                                     (units or {}).get(name, i.unit), low, high, i.choices,
                                     i.read_only))
            own[name] = annotations[name]
        cls.__annotations__ = own
        return parameter_set(cls)

    return wrap


def group(cls: type) -> Any:
    """Declare a nested parameter dataclass field (default: its defaults)."""
    return dataclasses.field(default_factory=cls, metadata={_META: None})


def _leaf_meta(f: dataclasses.Field) -> dict | None:
    return f.metadata.get(_META) if _META in f.metadata else None


def _is_group(f: dataclasses.Field) -> bool:
    return _META in f.metadata and f.metadata[_META] is None


def describe(cls: type, prefix: str = "") -> list[ParamInfo]:
    """List the leaf parameters of a parameter dataclass, depth first.

    Parameters
    ----------
    cls : type
        A dataclass made of :func:`param` and :func:`group` fields.
    prefix : str, optional
        Prepended to every name, with a dot.
    """
    out: list[ParamInfo] = []
    for f in dataclasses.fields(cls):
        name = f"{prefix}.{f.name}" if prefix else f.name
        if _is_group(f):
            out.extend(describe(f.default_factory, name))
            continue
        meta = _leaf_meta(f)
        if meta is None:
            continue
        out.append(ParamInfo(name=name, default=f.default, **meta))
    return out


#: Range of a ROS integer parameter (int64).
INT64_RANGE = (-2**63, 2**63 - 1)
#: Longest value shown in an error message, characters.
_SHOWN = 60


def shown(value: Any) -> str:
    """``repr(value)``, shortened to one readable piece of a message."""
    try:
        text = repr(value)
    except ValueError:  # an integer beyond Python's int-to-text limit
        return f"an integer of about {int(value.bit_length() * math.log10(2))} digits"
    return text if len(text) <= _SHOWN else f"{text[:_SHOWN - 20]}...{text[-12:]} " \
        f"({len(text)} characters)"


def _as_float(name: str, value: int) -> float:
    """An integer given for a float parameter, as a float (or a ParameterError)."""
    try:
        return float(value)
    except OverflowError:
        raise ParameterError(f"parameter '{name}' = {shown(value)} is too large for a "
                             "float") from None


def _check_value(info: ParamInfo, value: Any) -> None:
    expected = type(info.default)
    if expected is float and isinstance(value, int) and not isinstance(value, bool):
        value = _as_float(info.name, value)
    if expected is tuple:
        if not isinstance(value, (tuple, list)):
            raise ParameterError(
                f"parameter '{info.name}' must be a list of numbers, got {shown(value)}")
        values = list(value)
    else:
        if not isinstance(value, expected) or (expected is not bool and isinstance(value, bool)):
            raise ParameterError(
                f"parameter '{info.name}' must be of type {expected.__name__}, "
                f"got {type(value).__name__} {shown(value)}")
        values = [value]
    if info.choices and value not in info.choices:
        raise ParameterError(
            f"parameter '{info.name}' = {shown(value)} is not {info.range_text()}")
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            if expected is tuple:
                raise ParameterError(
                    f"parameter '{info.name}' must hold numbers, got {shown(v)}")
            continue
        if isinstance(v, float) and not math.isfinite(v):
            raise ParameterError(
                f"parameter '{info.name}' = {shown(v)} is not finite; range {info.range_text()}")
        if (info.low is not None and v < info.low) or (info.high is not None and v > info.high):
            raise ParameterError(
                f"parameter '{info.name}' = {shown(v)} is outside its range {info.range_text()}")
        if expected is int and not INT64_RANGE[0] <= v <= INT64_RANGE[1]:
            raise ParameterError(
                f"parameter '{info.name}' = {shown(v)} is outside the range of a ROS integer "
                f"[-2^63, 2^63 - 1]")


def check(obj: Any, prefix: str = "") -> None:
    """Validate every leaf of a parameter dataclass instance.

    Raises
    ------
    ParameterError
        Naming the first invalid parameter, its value and its range.
    """
    for f in dataclasses.fields(obj):
        name = f"{prefix}.{f.name}" if prefix else f.name
        value = getattr(obj, f.name)
        if _is_group(f):
            if not dataclasses.is_dataclass(value):
                raise ParameterError(f"parameter group '{name}' is not a parameter set")
            continue  # nested sets check themselves in their own __post_init__
        meta = _leaf_meta(f)
        if meta is not None:
            _check_value(ParamInfo(name=name, default=f.default, **meta), value)


def build(cls: type, values: Mapping[str, Any], prefix: str = "",
          strict: bool = True) -> Any:
    """Make a parameter dataclass from a flat map of dotted names.

    Parameters
    ----------
    cls : type
        The parameter dataclass.
    values : mapping of str to value
        Dotted names (relative to ``prefix``) to values; missing names keep
        their defaults.
    prefix : str, optional
        Prefix of the names in ``values``.
    strict : bool, optional
        Reject names that are not parameters of ``cls``.

    Raises
    ------
    ParameterError
        For an unknown name (when strict), a wrong type or a value out of range.
    """
    known = {i.name for i in describe(cls, prefix)}
    if strict:
        unknown = sorted(k for k in values if k not in known)
        if unknown:
            raise ParameterError(
                f"unknown parameter(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}")
    return _build(cls, values, prefix)


def _build(cls: type, values: Mapping[str, Any], prefix: str) -> Any:
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        name = f"{prefix}.{f.name}" if prefix else f.name
        if _is_group(f):
            kwargs[f.name] = _build(f.default_factory, values, name)
        elif _leaf_meta(f) is not None and name in values:
            v = values[name]
            if isinstance(f.default, float) and isinstance(v, int) and not isinstance(v, bool):
                v = _as_float(name, v)
            if isinstance(f.default, tuple) and isinstance(v, list):
                v = tuple(_as_float(name, e) if isinstance(e, int) and not isinstance(e, bool)
                          else e for e in v)
            # check here, with the full dotted name, before the nested set's
            # own __post_init__ sees it under its short name
            _check_value(ParamInfo(name=name, default=f.default, **_leaf_meta(f)), v)
            kwargs[f.name] = v
    return cls(**kwargs)


def flatten(obj: Any, prefix: str = "") -> dict[str, Any]:
    """Flat ``{dotted name: value}`` map of a parameter dataclass instance."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        name = f"{prefix}.{f.name}" if prefix else f.name
        value = getattr(obj, f.name)
        if _is_group(f):
            out.update(flatten(value, name))
        elif _leaf_meta(f) is not None:
            out[name] = value
    return out


def dotted(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mappings to a flat ``{dotted name: value}`` map, as rcl reads a params file."""
    out: dict[str, Any] = {}
    for k, v in tree.items():
        name = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, Mapping):
            out.update(dotted(v, name))
        else:
            out[name] = v
    return out


def as_tree(obj: Any, prefix: str = "") -> dict[str, Any]:
    """A parameter set instance as the nested mappings of a params file, tuples as lists.

    ``prefix`` (dotted) nests the whole set under it, e.g. ``bench``.
    """
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if _is_group(f):
            out[f.name] = as_tree(value)
        elif _leaf_meta(f) is not None:
            out[f.name] = list(value) if isinstance(value, tuple) else value
    for group in reversed(prefix.split(".") if prefix else []):
        out = {group: out}
    return out


def nested(flat: Mapping[str, Any], into: dict[str, Any] | None = None) -> dict[str, Any]:
    """A flat map of dotted names as nested mappings, tuples as lists, merged into
    ``into`` when given (:func:`dotted` reads it back)."""
    out: dict[str, Any] = {} if into is None else into
    for name, value in flat.items():
        *groups, leaf = name.split(".")
        node = out
        for g in groups:
            node = node.setdefault(g, {})
        node[leaf] = list(value) if isinstance(value, tuple) else value
    return out
