"""One generic check of raw configuration data, run before any table is validated.

:func:`raw_problems` walks the raw (TOML) data of a model alongside the
model's field annotations, so every field of every table — including tables
added later — is held to the same two rules without per-field code:

* every number must be finite (TOML's ``inf`` and ``nan`` are rejected
  anywhere, also inside lists and tables);
* a boolean is not a number: ``true`` given where a float or an integer is
  expected is rejected (pydantic would read it as 1).

Each problem is reported as ``key.path: rule; got value (description;
allowed: range)``, the range read from the field's ``gt``/``ge``/``lt``/``le``
constraints.
"""

from __future__ import annotations

import math
import types
from typing import Annotated, Any, Union, get_args, get_origin

import annotated_types
from pydantic import BaseModel
from pydantic.fields import FieldInfo

__all__ = ["raw_problems", "allowed_range", "field_info_at", "model_at", "describe_field"]


def _unwrap(ann: Any, value: Any = None) -> Any:
    """The annotation a raw value is checked against (Optional and Annotated removed)."""
    while get_origin(ann) is Annotated:
        ann = get_args(ann)[0]
    if get_origin(ann) in (Union, types.UnionType):
        args = [a for a in get_args(ann) if a is not type(None)]
        if len(args) == 1:
            return _unwrap(args[0], value)
        models = [a for a in args if isinstance(a, type) and issubclass(a, BaseModel)]
        if isinstance(value, dict) and len(models) == 1:
            return models[0]
        return None
    return ann


def _is_model(ann: Any) -> bool:
    return isinstance(ann, type) and issubclass(ann, BaseModel)


def allowed_range(info: FieldInfo | None) -> str:
    """The field's numeric constraints as text, e.g. ``"> 0, <= 1"`` (empty when none).

    Parameters
    ----------
    info : FieldInfo
    """
    if info is None:
        return ""
    parts = []
    for m in info.metadata:
        for cls, attr, sign in ((annotated_types.Gt, "gt", ">"), (annotated_types.Ge, "ge", ">="), (annotated_types.Lt, "lt", "<"), (annotated_types.Le, "le", "<=")):
            if isinstance(m, cls):
                parts.append(f"{sign} {getattr(m, attr)}")
    return ", ".join(parts)


def describe_field(info: FieldInfo | None) -> str:
    """``" (description; allowed: range)"`` for a field, or ``""`` when it has neither.

    Parameters
    ----------
    info : FieldInfo
    """
    if info is None:
        return ""
    # a description that states its range ("0 < ε < 1") is not repeated
    rng = "" if any(c in (info.description or "") for c in "<>≤≥") else allowed_range(info)
    bits = [b for b in (info.description or "", f"allowed: {rng}" if rng else "") if b]
    return f" ({'; '.join(bits)})" if bits else ""


def field_info_at(model: type[BaseModel], loc: tuple) -> FieldInfo | None:
    """The field info of the dotted location ``loc`` under ``model`` (None if it is not a field).

    A location inside a list or tuple field (``obstacles.circles.0``, ``failures.window.1``)
    gives the list field's info.

    Parameters
    ----------
    model : type[BaseModel]
    loc : tuple
    """
    keys = [i for i, part in enumerate(loc) if not isinstance(part, int)]
    if not keys:
        return None
    last = keys[-1]
    holder = model_at(model, tuple(loc[:last]))
    return holder.model_fields.get(str(loc[last])) if holder is not None else None


def _element(ann: Any) -> Any:
    """The element annotation of ``list[X]``, ``tuple[X, ...]``/``tuple[X, Y]`` (first) or ``dict[K, X]``."""
    origin, args = get_origin(ann), get_args(ann)
    if origin in (list, tuple) and args:
        return _unwrap(args[0], {})
    if origin is dict and len(args) == 2:
        return _unwrap(args[1], {})
    return None


def model_at(model: type[BaseModel], loc: tuple) -> type[BaseModel] | None:
    """The model (table) at the location ``loc`` under ``model``, looking through optional tables and lists.

    Parameters
    ----------
    model : type[BaseModel]
    loc : tuple
    """
    current: Any = model
    for part in loc:
        if _is_model(current) and not isinstance(part, int):
            info = current.model_fields.get(str(part))
            current = _unwrap(info.annotation, {}) if info is not None else None
        else:
            current = _element(current)
        if current is None:
            return None
    return current if _is_model(current) else None


def _show(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value)


def _walk(value: Any, ann: Any, path: str, info: FieldInfo | None, out: list[str]) -> None:
    if isinstance(value, BaseModel):
        value = value.model_dump()
    ann = _unwrap(ann, value)
    if isinstance(value, bool):
        if ann in (float, int):
            out.append(f"{path}: must be a number, not a boolean; got {_show(value)}{describe_field(info)}")
        return
    if isinstance(value, float):
        if not math.isfinite(value):
            out.append(f"{path}: must be a finite number; got {value!r}{describe_field(info)}")
        return
    if isinstance(value, dict):
        for key, item in value.items():
            if _is_model(ann):
                sub = ann.model_fields.get(str(key))
                _walk(item, sub.annotation if sub else None, f"{path}.{key}" if path else str(key), sub, out)
            else:
                args = get_args(ann) if get_origin(ann) is dict else ()
                _walk(item, args[1] if len(args) == 2 else None, f"{path}.{key}", info, out)
        return
    if isinstance(value, (list, tuple)):
        origin, args = get_origin(ann), get_args(ann)
        for i, item in enumerate(value):
            if origin is list and args:
                elem = args[0]
            elif origin is tuple and args:
                elem = args[0] if (len(args) == 2 and args[1] is Ellipsis) else (args[i] if i < len(args) else None)
            else:
                elem = None
            _walk(item, elem, f"{path}[{i}]", info, out)


def raw_problems(data: Any, model: type[BaseModel]) -> list[str]:
    """Every non-finite number and every boolean-for-number in raw ``data`` for ``model``.

    Parameters
    ----------
    data : dict (or a model instance)
        Raw input of ``model``, e.g. a TOML table.
    model : type of BaseModel

    Returns
    -------
    list of str
        One message per problem, in the order of the data; empty when clean.
    """
    out: list[str] = []
    if isinstance(data, (dict, BaseModel)):
        _walk(data, model, "", None, out)
    return out
