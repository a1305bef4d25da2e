"""Scenario YAML: loading (files, text, built-in names), overlays, and writing.

An **overlay** is YAML applied on top of a scenario with
``yaml_load_typed(..., defaults=scenario)``: only the fields it names change, nested
sections merge. ``nfvs-drake run --set 'gains.k1: 2e5' --set-file lab.yaml`` applies them
in order, and every other command-line override (``--duration``, ``--controller``, …) is
an overlay too, so a run is always "a scenario plus overlays", validated once.

:func:`dump_scenario` writes only the fields that differ from a base (the schema's
defaults unless given), so a scenario file reads like a list of its choices.
"""

from __future__ import annotations

import copy
import difflib
from pathlib import Path

from pydrake.common.yaml import yaml_dump, yaml_dump_typed, yaml_load, yaml_load_typed

from .builtins import builtin_scenarios
from .lab_checks import board_points_conflict
from .schema import Scenario, ScenarioError
from .validation import validate
from .yaml_fields import check_yaml_fields

YAML_SUFFIXES = (".yaml", ".yml")


def _load(text: str | None, filename: str | None, defaults: Scenario, what: str) -> Scenario:
    try:
        data = yaml_load(filename=filename) if filename is not None else yaml_load(data=text)
    except Exception as err:  # a YAML syntax error, or a file that cannot be read
        raise ScenarioError(f"invalid {what}: cannot read it as YAML: {_one_line(err)}") from None
    if _expand_shorthands(data):  # typed loading reads the rewritten text
        text, filename = yaml_dump(data), None
    try:
        check_yaml_fields(data, Scenario)
    except ScenarioError as err:
        raise ScenarioError(f"invalid {what}: {err}") from None
    try:
        if filename is not None:
            s = yaml_load_typed(schema=Scenario, filename=filename, defaults=copy.deepcopy(defaults))
        else:
            s = yaml_load_typed(schema=Scenario, data=text, defaults=copy.deepcopy(defaults))
    except Exception as err:  # yaml_load_typed raises RuntimeError / TypeError for schema errors
        raise ScenarioError(f"invalid {what}: {err}") from None
    # target.points beside a board, named in the same YAML or kept from before the kind became
    # a board: refused on every path (file, overlay file, --set), as a file alone is
    target = data.get("target") if isinstance(data.get("target"), dict) else {}
    kind_changed = "kind" in target and str(defaults.target.kind) != str(s.target.kind)
    conflict = board_points_conflict(s) if ("points" in target or kind_changed) else None
    if conflict:
        raise ScenarioError(f"invalid {what}: {conflict}")
    return s


# Sections that may be given by their kind alone: ``robot: iiwa`` means ``robot: {kind: iiwa}``.
SHORTHAND_SECTIONS = ("robot",)


def _expand_shorthands(data) -> bool:
    """Rewrite ``SECTION: word`` as ``SECTION: {kind: word}`` for the sections in
    ``SHORTHAND_SECTIONS``, in place; True if anything was rewritten."""
    changed = False
    if isinstance(data, dict):
        for section in SHORTHAND_SECTIONS:
            if isinstance(data.get(section), str):
                data[section] = {"kind": data[section]}
                changed = True
    return changed


def _one_line(err: Exception) -> str:
    """A YAML parser error as one line: the problem and where (PyYAML's marks), else the
    first line of the message."""
    mark, problem = getattr(err, "problem_mark", None), getattr(err, "problem", None)
    if problem and mark is not None:
        return f"{problem} (line {mark.line + 1}, column {mark.column + 1})"
    return (str(err).strip().splitlines() or [type(err).__name__])[0]


def load_scenario(path_or_text: str | Path) -> Scenario:
    """Load and validate a scenario YAML file (or YAML text). Fields the YAML leaves out
    keep the schema's defaults."""
    p = Path(path_or_text)
    if p.suffix in YAML_SUFFIXES:
        if not p.exists():
            raise ScenarioError(f"scenario file {str(p)!r} does not exist")
        s = _load(None, str(p), Scenario(), f"scenario file {p}")
        resolve_relative_files(s, p.parent)
    else:
        s = _load(str(path_or_text), None, Scenario(), "scenario text")
    conflict = board_points_conflict(s)
    if conflict:
        raise ScenarioError(f"scenario '{s.name}': {conflict}")
    return validate(s)


def resolve_relative_files(s: Scenario, folder: Path) -> Scenario:
    """Make the scenario's file fields (camera.calibration_file, robot.camera_mount_file)
    absolute, relative to ``folder`` (the scenario file's)."""
    for section, name in ((s.camera, "calibration_file"), (s.robot, "camera_mount_file")):
        value = getattr(section, name)
        if value and not Path(value).is_absolute():
            setattr(section, name, str((Path(folder) / value).resolve()))
    return s


def get_scenario(name_or_path: str) -> Scenario:
    """A built-in scenario by name, or a YAML file path."""
    builtins = builtin_scenarios()
    if name_or_path in builtins:
        return validate(builtins[name_or_path])
    if Path(name_or_path).suffix in YAML_SUFFIXES:
        return load_scenario(name_or_path)
    raise ScenarioError(f"unknown scenario {name_or_path!r}: use one of {sorted(builtins)} or a path to a .yaml file")


def apply_overlay(s: Scenario, yaml_text: str, source: str = "overlay") -> Scenario:
    """A validated copy of ``s`` with the YAML mapping ``yaml_text`` applied on top."""
    return validate(_load(yaml_text, None, s, source))


def apply_overlay_file(s: Scenario, path: str | Path) -> Scenario:
    """:func:`apply_overlay` with the contents of a YAML file."""
    p = Path(path)
    if not p.is_file():
        raise ScenarioError(f"overlay file {str(p)!r} does not exist")
    return validate(_load(None, str(p), s, f"overlay file {p}"))


def overlay_from_assignment(assignment: str) -> str:
    """YAML text for one ``--set`` argument ``'section.field: value'`` (value in YAML,
    e.g. ``'gains.K_v: [1, 1, 2]'``). The dotted path is checked against the schema so a
    typo gets a "did you mean" instead of a parse error."""
    key, sep, value = assignment.partition(":")
    key = key.strip()
    if not sep or not key or not value.strip():
        raise ScenarioError(f"--set expects 'FIELD: VALUE' (e.g. 'gains.k1: 2e5'), got {assignment!r}")
    _check_field_path(key)
    text = value.strip()
    for part in reversed(key.split(".")):
        text = f"{{{part}: {text}}}"
    return text


def _check_field_path(key: str) -> None:
    node, path = Scenario(), []
    for part in key.split("."):
        fields = list(vars(node)) if hasattr(node, "__dataclass_fields__") else []
        if not fields:
            return  # below a dataclass (a Transform, SimulatorConfig or dict): the loader checks it
        if part not in fields:
            where = ".".join(path) or "the scenario"
            close = difflib.get_close_matches(part, fields, n=1)
            hint = f"; did you mean '{'.'.join(path + close)}'?" if close else f"; fields: {', '.join(fields)}"
            raise ScenarioError(f"--set {key}: {where} has no field '{part}'{hint}")
        node = getattr(node, part)
        path.append(part)


def dump_scenario(s: Scenario, header: str = "", base: Scenario | None = None) -> str:
    """YAML of the fields of ``s`` that differ from ``base`` (default: ``Scenario()``),
    preceded by ``header`` as comment lines. :func:`load_scenario` reads it back to ``s``."""
    text = yaml_dump_typed(s, defaults=Scenario() if base is None else base)
    if header:
        text = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines()) + text
    return text


__all__ = ["apply_overlay", "apply_overlay_file", "dump_scenario", "get_scenario", "load_scenario",
           "overlay_from_assignment"]
