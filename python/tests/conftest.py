"""The package's pytest suite (python/tests), run by tests/python.rs:

    UNREP_CLI=target/debug/unrep UNREP_EXTERNAL=DIR/summary.json python -m pytest python/tests

UNREP_CLI is the CLI binary every figure is compared with; UNREP_EXTERNAL
the summary.json of unrep-full run over zenoh with nodes/controller-py's
external controller (tests/python.rs runs it; run.mcap beside it).
"""

import json
import os
import pathlib
import subprocess
import sys

import pytest

import unrep

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "nodes/controller-py"))


def scenario_path(name: str) -> pathlib.Path:
    return ROOT / "config/scenarios" / f"{name}.toml"


@pytest.fixture(scope="session")
def root() -> pathlib.Path:
    return ROOT


@pytest.fixture(scope="session")
def cli():
    """The CLI: ``cli(*args)`` returns its standard output."""
    exe = os.environ["UNREP_CLI"]

    def run(*args: str) -> str:
        o = subprocess.run([exe, *args], cwd=ROOT, capture_output=True, text=True)
        assert o.returncode == 0, o.stderr
        return o.stdout

    return run


@pytest.fixture(scope="session")
def full() -> unrep.Scenario:
    return unrep.Scenario.load(str(scenario_path("unrep-full")))


@pytest.fixture(scope="session")
def calm() -> unrep.Scenario:
    return unrep.Scenario.load(str(scenario_path("unrep-calm")))


@pytest.fixture(scope="session")
def full_by_cli(cli, tmp_path_factory) -> pathlib.Path:
    """The CLI's in-process run of unrep-full: its folder (summary.json, run.mcap)."""
    out = tmp_path_factory.mktemp("cli") / "full"
    cli("run", str(scenario_path("unrep-full")), "--inproc", "--out", str(out))
    return out


@pytest.fixture(scope="session")
def full_run(full) -> unrep.Run:
    return unrep.run(full)


@pytest.fixture(scope="session")
def external() -> pathlib.Path:
    return pathlib.Path(os.environ["UNREP_EXTERNAL"])


def summary_of(folder: pathlib.Path) -> dict:
    return json.loads((folder / "summary.json").read_text())
