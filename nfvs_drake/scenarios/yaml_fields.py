"""Field-by-field check of scenario YAML against the schema, before ``yaml_load_typed``.

``yaml_load_typed`` reports a misspelt field without its section ("The fields ['kapa']
were unknown to the schema") and a wrong type without any field ("could not convert
string to float: 'fast'"). :func:`check_yaml_fields` walks the plain YAML data (from
``pydrake.common.yaml.yaml_load``) beside the schema and raises
:class:`~nfvs_drake.scenarios.schema.ScenarioError` naming the dotted field and what it
expected — ``gains.k1: expected a number, got 'fast'``; ``gains: no field 'kapa'; did you
mean 'kappa'?`` — so every message names a field. Values are only type-checked here;
ranges (finite, positive, …) are checked on the loaded scenario by ``validation.py``.
"""

from __future__ import annotations

import dataclasses
import difflib
import typing

from pydrake.common.schema import Transform
from pydrake.systems.analysis import SimulatorConfig

from .schema import ScenarioError

_ROTATION_TAGS = {"!Rpy": ("deg",), "!AngleAxis": ("angle_deg", "axis")}
_ROTATION_HINT = "write e.g. 'rotation: !Rpy {deg: [180, 0, 0]}' or 'rotation: !AngleAxis {angle_deg: 30, axis: [0, 0, 1]}'"


def _name(path: str) -> str:
    return path or "the scenario"


def _show(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _fail(path: str, expected: str, value) -> typing.NoReturn:
    raise ScenarioError(f"{_name(path)}: expected {expected}, got {_show(value)}")


def _join(path: str, key) -> str:
    return f"{path}.{key}" if path else str(key)


def _check_keys(data: dict, fields: list[str], path: str) -> None:
    for key in data:
        if key == "_tag":
            continue
        if key not in fields:
            close = difflib.get_close_matches(str(key), fields, n=1, cutoff=0.6)
            hint = f"; did you mean '{_join(path, close[0])}'?" if close else f"; its fields are: {', '.join(fields)}"
            raise ScenarioError(f"{_name(path)} has no field '{key}'{hint}")


def _is_number(value) -> bool:
    if isinstance(value, bool):
        return False
    if isinstance(value, (int, float)):
        return True
    if isinstance(value, str):  # YAML 1.1 reads 1e-4 as a string; yaml_load_typed converts it
        try:
            float(value)
        except ValueError:
            return False
        return True
    return False


def _is_integer(value) -> bool:
    if isinstance(value, bool):
        return False
    if isinstance(value, int):
        return True
    if isinstance(value, str):
        try:
            int(value)
        except ValueError:
            return False
        return True
    return False


def _check_vector(value, path: str, size: int | None = None) -> None:
    if not isinstance(value, list) or not all(_is_number(v) for v in value) or (size and len(value) != size):
        _fail(path, f"a list of {size} numbers" if size else "a list of numbers", value)


def _check_transform(value, path: str) -> None:
    if not isinstance(value, dict):
        _fail(path, "a pose mapping with 'translation' (m) and 'rotation'", value)
    if "_tag" in value:
        raise ScenarioError(f"{path}: a scenario pose must be deterministic (got the tag {value['_tag']}); "
                            "random poses belong to a Monte Carlo spec")
    _check_keys(value, [f.name for f in Transform.__fields__], path)
    if "translation" in value:
        if isinstance(value["translation"], dict):
            raise ScenarioError(f"{path}.translation: expected a list of 3 numbers (m); random translations "
                                "are not supported in a scenario")
        _check_vector(value["translation"], f"{path}.translation", 3)
    if value.get("base_frame") is not None and not isinstance(value["base_frame"], str):
        _fail(f"{path}.base_frame", "a frame name", value["base_frame"])
    if "rotation" in value:
        _check_rotation(value["rotation"], f"{path}.rotation")


def _check_rotation(value, path: str) -> None:
    if not isinstance(value, dict):
        raise ScenarioError(f"{path}: expected a tagged rotation, got {_show(value)}; {_ROTATION_HINT}")
    tag = value.get("_tag")
    if tag is None:
        if value:  # an untagged mapping is the identity and takes no fields
            raise ScenarioError(f"{path}: a rotation with fields {sorted(value)} needs a tag; {_ROTATION_HINT}")
        return
    if tag not in _ROTATION_TAGS:
        raise ScenarioError(f"{path}: unsupported rotation tag {tag} (a scenario pose is deterministic); "
                            f"{_ROTATION_HINT}")
    _check_keys(value, list(_ROTATION_TAGS[tag]), path)
    for key in _ROTATION_TAGS[tag]:
        if key == "angle_deg":
            if key in value and not _is_number(value[key]):
                _fail(f"{path}.{key}", "a number (deg)", value[key])
        elif key in value:
            _check_vector(value[key], f"{path}.{key}", 3)


def _check_value(value, kind, path: str) -> None:
    origin = typing.get_origin(kind)
    if kind is float:
        if not _is_number(value):
            _fail(path, "a number", value)
    elif kind is int:
        if not _is_integer(value):
            _fail(path, "an integer", value)
    elif kind is bool:
        if not isinstance(value, bool):
            _fail(path, "true or false", value)
    elif kind is str:
        if not isinstance(value, str):
            _fail(path, "a string (quote it)", value)
    elif origin is list:
        (item,) = typing.get_args(kind)
        if not isinstance(value, list):
            _fail(path, "a list", value)
        for i, v in enumerate(value):
            _check_value(v, item, f"{path}[{i}]")
    elif origin is dict:
        if not isinstance(value, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                                  for k, v in value.items() if k != "_tag"):
            _fail(path, "a mapping of names to strings", value)
    elif kind is Transform:
        _check_transform(value, path)
    elif kind is SimulatorConfig:
        _check_section(value, {f.name: f.type for f in SimulatorConfig.__fields__}, path)
    elif dataclasses.is_dataclass(kind):
        _check_section(value, _dataclass_fields(kind), path)


def _dataclass_fields(kind) -> dict:
    hints = typing.get_type_hints(kind)  # resolves string annotations (``from __future__``)
    return {f.name: hints[f.name] for f in dataclasses.fields(kind)}


def _check_section(data, fields: dict, path: str) -> None:
    if not isinstance(data, dict):
        shown = ", ".join(list(fields)[:6]) + (", ..." if len(fields) > 6 else "")
        _fail(path, f"a mapping of fields ({shown})", data)
    _check_keys(data, list(fields), path)
    for key, value in data.items():
        if key != "_tag":
            _check_value(value, fields[key], _join(path, key))


def check_yaml_fields(data, schema) -> None:
    """Raise ScenarioError unless the plain YAML ``data`` fits the dataclass ``schema``:
    only its fields (nested sections recursively), values of the right types."""
    if not isinstance(data, dict):
        raise ScenarioError(f"the YAML must be a mapping of scenario fields, got {_show(data)}")
    _check_section(data, _dataclass_fields(schema), "")


__all__ = ["check_yaml_fields"]
