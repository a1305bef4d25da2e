"""The command-line reference page (docs/cli.md) is generated from the parser and cannot
drift: it equals the generator's output, names every sub-command and flag, every exit code,
and no help text shows argparse's escaped percent ("%%")."""

import contextlib
import io

import pytest

from helpers import DOCS
from nfvs_drake.cli import build_parser, exit_codes
from nfvs_drake.cli.reference import cli_reference_markdown, subcommands

REGENERATE = "python -m nfvs_drake.cli.reference > docs/cli.md"


def test_the_cli_page_is_the_parsers_output():
    assert (DOCS / "cli.md").read_text() == cli_reference_markdown(), f"docs/cli.md is stale: {REGENERATE}"


def test_the_cli_page_names_every_command_flag_default_and_exit_code():
    page = (DOCS / "cli.md").read_text()
    commands = subcommands()
    assert {"run", "hardware-sim", "replay", "montecarlo", "compare", "diagrams", "scenarios", "target",
            "list"} <= set(commands)
    for name, parser in commands.items():
        assert f"## `nfvs-drake {name}`" in page
        section = page.split(f"## `nfvs-drake {name}`")[1].split("\n## ")[0]
        for action in parser._actions:
            for flag in action.option_strings:
                if flag not in ("-h", "--help"):
                    assert f"`{flag}`" in section, f"{name} {flag} missing from docs/cli.md"
            if isinstance(action.default, (int, float, str)) and action.option_strings and action.nargs != 0:
                assert f"`{action.default}`" in section, f"{name} {action.option_strings[0]}: default not shown"
    for code, meaning in exit_codes.MEANINGS:
        assert f"| {code} | {meaning} |" in page


@pytest.mark.parametrize("name", [None, *subcommands()])
def test_no_help_text_shows_an_escaped_percent(name):
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit):
        build_parser().parse_args(["--help"] if name is None else [name, "--help"])
    assert "%%" not in out.getvalue()
    assert "%%" not in cli_reference_markdown()
