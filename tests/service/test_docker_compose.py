"""docker/compose.yaml stays consistent with the code: every service command is a real CLI
command with real options, every REPLAYBENCH_* variable is a real setting."""

from pathlib import Path

import click
import pytest
import yaml

from replaybench.cli import cli
from replaybench.service.settings import Settings

DOCKER = Path(__file__).resolve().parents[2] / "docker"


def _resolve(group: click.Command, argv: list[str]) -> tuple[click.Command, list[str]]:
    """The (sub)command ``argv`` names, through click's lookup (the top group loads lazily)."""
    cmd, rest = group, list(argv)
    while isinstance(cmd, click.Group) and rest:
        sub = cmd.get_command(click.Context(cmd), rest[0])
        if sub is None:
            break
        cmd, rest = sub, rest[1:]
    return cmd, rest


def _check_options(cmd: click.Command, args: list[str]) -> None:
    opts = {o for p in cmd.params for o in getattr(p, "opts", [])}
    for a in args:
        if a.startswith("--"):
            assert a.split("=")[0] in opts, f"{cmd.name}: no option {a}"
    cmd.make_context(cmd.name, list(args), resilient_parsing=False)  # parses: types and arity are right


def _dask_command(name: str) -> click.Command:
    distributed = pytest.importorskip("distributed")
    from distributed.cli import dask_scheduler, dask_worker

    assert distributed
    return {"scheduler": dask_scheduler.main, "worker": dask_worker.main}[name]


def _services():
    compose = yaml.safe_load((DOCKER / "compose.yaml").read_text())
    return compose["services"]


def test_compose_commands_exist():
    seen = set()
    for name, svc in _services().items():
        command = svc.get("command")
        if command is None:
            continue
        if command[0] == "replaybench":
            cmd, rest = _resolve(cli, command[1:])
            assert cmd is not cli, f"{name}: {command[1]} is not a replaybench command"
            _check_options(cmd, rest)
            seen.add("replaybench " + cmd.name)
        elif command[0] == "dask":
            _check_options(_dask_command(command[1]), command[2:])
            seen.add("dask " + command[1])
        else:
            raise AssertionError(f"{name}: unexpected command {command}")
    assert seen == {"replaybench serve", "dask scheduler", "dask worker"}


def test_compose_environment_is_real_settings():
    fields = {f"REPLAYBENCH_{k.upper()}" for k in Settings.model_fields}
    used = set()
    for name, svc in _services().items():
        for var, value in (svc.get("environment") or {}).items():
            if var.startswith("REPLAYBENCH_"):
                assert var in fields, f"{name}: {var} is not a setting"
                used.add(var)
                Settings(**{var.removeprefix("REPLAYBENCH_").lower(): value})  # the value validates
    assert {"REPLAYBENCH_DATABASE_URL", "REPLAYBENCH_STORAGE"} <= used
    api = _services()["api"]
    assert "dask://scheduler:8786" in api["command"] and "storage:/data" in _services()["worker"]["volumes"]


def test_dockerfile_warms_numba_and_runs_serve():
    text = (DOCKER / "Dockerfile").read_text()
    assert "NUMBA_CACHE_DIR" in text and "docker/warm_numba.py" in text
    assert (DOCKER / "warm_numba.py").is_file()
    cmd_line = next(line for line in text.splitlines() if line.startswith("CMD"))
    cmd, rest = _resolve(cli, yaml.safe_load(cmd_line[3:])[1:])
    _check_options(cmd, rest)


def test_image_installs_the_drivers_compose_uses():
    """The compose file runs PostgreSQL through psycopg and a Dask executor: the image installs both
    extras, and they are real extras of pyproject.toml."""
    import re
    import tomllib

    extras = tomllib.loads((DOCKER.parent / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    install = re.search(r"pip install '\.\[([a-z,]+)\]'", (DOCKER / "Dockerfile").read_text())
    assert install, "the Dockerfile installs the package with its extras: pip install '.[...]'"
    wanted = set(install.group(1).split(","))
    assert wanted <= set(extras) and {"postgres", "dask"} <= wanted
    assert any(d.startswith("psycopg") for d in extras["postgres"])
    api = _services()["api"]
    assert api["environment"]["REPLAYBENCH_DATABASE_URL"].startswith("postgresql+psycopg://")
