"""The lazy command table names exactly the commands each module registers."""

import importlib
import subprocess
import sys

import click

from replaybench.cli import COMMAND_MODULES, COMMANDS, main


def test_command_table_matches_the_modules():
    for module in COMMAND_MODULES:
        group = click.Group()
        importlib.import_module(module).register(group)
        listed = {name for name, mod in COMMANDS.items() if mod == module}
        assert set(group.commands) == listed, module


def test_one_command_imports_only_its_module():
    code = ("import sys; from replaybench.cli import main; main(['inspect', '--help']); "
            "print(sorted(m for m in sys.modules if m.startswith(('numba', 'fastapi', 'scipy'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]"


def test_help_lists_every_command(capsys):
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    for name in COMMANDS:
        assert name in text


def test_unknown_command_is_a_one_line_error(capsys):
    assert main(["no-such-command"]) == 2
    assert "No such command" in capsys.readouterr().err
