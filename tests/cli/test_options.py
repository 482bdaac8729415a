"""One meaning per option name: every option of every command is in cli/options.py's
OPTION_MEANINGS, and README.md's table of them is generated from it."""

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_every_option_has_one_meaning_and_the_readme_table_is_up_to_date():
    from hpe_cli.cli.options import render_readme

    readme = (REPO / "README.md").read_text(encoding="utf-8")
    assert render_readme(readme) == readme, "run: python -m hpe_cli.cli.options"


def test_a_name_is_the_same_kind_of_value_in_every_command():
    import importlib

    import click

    from hpe_cli.cli.main import COMMANDS

    kinds: dict[str, set[str]] = {}
    for module, _ in COMMANDS.values():
        for p in importlib.import_module(module).command.params:
            if isinstance(p, click.Option):
                kind = "flag" if p.is_flag else type(p.type).__name__
                kinds.setdefault(max(p.opts, key=len), set()).add(kind)
    mixed = {name: k for name, k in kinds.items() if len({x.replace("Range", "") for x in k}) > 1}
    assert not mixed, mixed
