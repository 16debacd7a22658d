"""The ``replaybench`` command. Each group of commands lives in its own module here; this file
assembles them and turns every error into one line on stderr and a non-zero exit."""

from __future__ import annotations

import importlib
import logging
import os
import sys

import click

from replaybench import __version__
from replaybench.core.errors import ReplaybenchError

__all__ = ["main", "cli"]

# command name → the module whose ``register(group)`` defines it. Modules are imported only when
# one of their commands runs (or for the full --help listing), so `replaybench inspect` does not
# pay for numba, scipy and FastAPI. tests/cli/test_lazy_commands.py keeps this table in step.
COMMANDS = {
    "import-iq": "replaybench.cli.store_cmds",
    "export-iq": "replaybench.cli.store_cmds",
    "inspect": "replaybench.cli.store_cmds",
    "recover": "replaybench.cli.store_cmds",
    "synth": "replaybench.cli.synth_cmds",
    "impair": "replaybench.cli.impair_cmds",
    "analyze": "replaybench.cli.impair_cmds",
    "receive": "replaybench.cli.receive_cmds",
    "score": "replaybench.cli.score_cmds",
    "run": "replaybench.cli.run_cmds",
    "compare": "replaybench.cli.compare_cmds",
    "export-foxglove": "replaybench.cli.foxglove_cmds",
    "campaign": "replaybench.cli.service_cmds",
    "serve": "replaybench.cli.service_cmds",
    "token": "replaybench.cli.service_cmds",
    "regress": "replaybench.cli.regress_cmds",
    "demo": "replaybench.cli.demo_cmd",
}
COMMAND_MODULES = tuple(dict.fromkeys(COMMANDS.values()))


class _LazyGroup(click.Group):
    """A click group that imports a command's module on first use."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._loaded: dict[str, click.Group] = {}

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        module = COMMANDS.get(cmd_name)
        if module is None:
            return None
        if module not in self._loaded:
            holder = click.Group()
            importlib.import_module(module).register(holder)
            self._loaded[module] = holder
        return self._loaded[module].commands.get(cmd_name)


@click.group(cls=_LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="replaybench")
@click.option("-v", "--verbose", count=True, help="More log output (-v info, -vv debug).")
def cli(verbose: int) -> None:
    """replaybench — GNSS record-and-replay test bench."""
    level = logging.WARNING - 10 * min(verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the command, map errors to a one-line message and an exit code."""
    try:
        cli.main(args=argv, prog_name="replaybench", standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("replaybench: aborted", err=True)
        return 130
    except click.ClickException as exc:
        exc.show()
        return exc.exit_code
    except ReplaybenchError as exc:
        click.echo(f"replaybench: error: {exc}", err=True)
        return exc.exit_code
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    except KeyboardInterrupt:
        click.echo("replaybench: interrupted", err=True)
        return 130
    except BrokenPipeError:
        return 0
    except OSError as exc:
        click.echo(f"replaybench: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), err=True)
        return 2
    except Exception as exc:  # noqa: BLE001 - last line of defence: never a traceback to the user
        if os.environ.get("REPLAYBENCH_DEBUG"):
            raise
        click.echo(f"replaybench: internal error: {type(exc).__name__}: {exc} "
                   "(set REPLAYBENCH_DEBUG=1 for a traceback)", err=True)
        return 3
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
