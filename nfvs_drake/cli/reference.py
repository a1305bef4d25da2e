"""The command-line reference page, generated from the argument parser itself: every
sub-command with its usage, every flag with its value, default and help, and the exit
codes. ``docs/cli.md`` is this module's output (a test fails when it is stale)::

    python -m nfvs_drake.cli.reference > docs/cli.md
"""

from __future__ import annotations

import argparse
import re

from . import exit_codes
from .parser import build_parser

HEADER = """# Command-line reference

<!-- Generated from the parser: python -m nfvs_drake.cli.reference > docs/cli.md
     (tests/docs/test_cli_reference.py fails when this page is stale). Do not edit by hand. -->

Every command and flag of `nfvs-drake`, as `nfvs-drake COMMAND --help` prints them. A flag
that changes the scenario is an overlay: its default "scenario" means the scenario's own
value is kept (see [Scenarios](scenarios.md) and [Scenario fields](scenario-fields.md)).
Units: s (seconds), Hz, px, m, rad unless a flag says otherwise.
"""


def subcommands(parser: argparse.ArgumentParser | None = None) -> dict[str, argparse.ArgumentParser]:
    """``{name: sub-parser}`` of ``nfvs-drake``, in the order ``--help`` lists them."""
    parser = parser or build_parser()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _usage(p: argparse.ArgumentParser) -> str:
    fmt = argparse.HelpFormatter(p.prog, width=100, max_help_position=30)
    fmt.add_usage(p.usage, p._actions, p._mutually_exclusive_groups)
    return fmt.format_help().strip()


def _cell(text) -> str:
    """Text for one table cell: one line, pipes and brackets escaped (no link syntax)."""
    return " ".join(str(text).split()).replace("|", "\\|").replace("[", "\\[").replace("]", "\\]")


def _value(action: argparse.Action) -> str:
    if action.nargs == 0:
        return "–"
    if action.choices is not None and action.metavar is None:
        return " or ".join(f"`{c}`" for c in action.choices)
    metavar = action.metavar or action.dest.upper()
    if isinstance(metavar, tuple):
        metavar = " ".join(metavar)
    elif action.nargs == 2:
        metavar = f"{metavar} {metavar}"
    if action.nargs in ("+", "*"):
        metavar += " ..."
    return " or ".join(f"`{part}`" for part in metavar.split("|"))


def _is_overlay(action: argparse.Action) -> bool:
    """A flag whose absence keeps the scenario's value (its help names the overlay)."""
    text = action.help or ""
    return "(overlay " in text or "the scenario's" in text


def _is_spec_override(action: argparse.Action) -> bool:
    return "the spec's" in (action.help or "")


def _default(action: argparse.Action) -> str:
    if action.nargs == 0:
        return "off"
    if action.default is None or action.default == argparse.SUPPRESS:
        if action.required or not action.option_strings:
            return "required"
        if _is_overlay(action):
            return "scenario"
        if _is_spec_override(action):
            return "spec"
        stated = re.search(r"\(default: ([^;)]+)", action.help or "")
        return f"`{stated.group(1).strip()}`" if stated else "–"
    if isinstance(action.default, (list, tuple)):
        return "`" + " ".join(str(v) for v in action.default) + "`"
    return f"`{action.default}`"


def _help(p: argparse.ArgumentParser, action: argparse.Action) -> str:
    text = action.help or ""
    if "%" in text:  # argparse's own %(default)s etc.
        text = argparse.HelpFormatter(p.prog)._expand_help(action)
    return _cell(text)


def _flag_rows(p: argparse.ArgumentParser) -> list[str]:
    rows = []
    for action in p._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        name = ", ".join(f"`{o}`" for o in action.option_strings) if action.option_strings else f"`{action.dest}`"
        value = _value(action) if action.option_strings else f"`{action.metavar or action.dest.upper()}`"
        rows.append(f"| {name} | {value} | {_default(action)} | {_help(p, action)} |")
    return rows


def _section(name: str, p: argparse.ArgumentParser, summary: str) -> list[str]:
    lines = [f"## `nfvs-drake {name}`", "", _cell(p.description or summary), "", "```text", _usage(p), "```", ""]
    rows = _flag_rows(p)
    if rows:
        lines += ["| argument | value | default | what it does |", "|---|---|---|---|", *rows, ""]
    epilog = (p.epilog or "").replace(exit_codes.HELP, "").strip()
    if epilog:
        lines += ["```text", epilog, "```", ""]
    return lines


def cli_reference_markdown() -> str:
    """The page ``docs/cli.md``: the global flags, each sub-command, the exit codes."""
    parser = build_parser()
    summaries = {}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            summaries = {a.dest: a.help for a in action._choices_actions}
    lines = [HEADER, "## Commands", "", "| command | what it does |", "|---|---|"]
    commands = subcommands(parser)
    lines += [f"| [`{n}`](#nfvs-drake-{n.replace('-', '-')}) | {_cell(summaries.get(n, ''))} |" for n in commands]
    lines += ["", "## Global flags", "", "Given before the command (`nfvs-drake --debug run task4`).", "",
              "| argument | value | default | what it does |", "|---|---|---|---|"]
    lines += [r for r in _flag_rows(parser) if not r.startswith("| `command`")]
    lines.append("")
    for name, p in commands.items():
        lines += _section(name, p, summaries.get(name, ""))
    lines += ["## Exit codes", "", "The same for every command (`nfvs-drake --help` lists them; what to do about each: "
              "[Troubleshooting](troubleshooting.md)).", "", "| code | meaning |", "|---|---|"]
    lines += [f"| {code} | {_cell(meaning)} |" for code, meaning in exit_codes.MEANINGS]
    return "\n".join(lines).rstrip() + "\n"


def main() -> None:
    print(cli_reference_markdown(), end="")


if __name__ == "__main__":
    main()

__all__ = ["cli_reference_markdown", "subcommands"]
