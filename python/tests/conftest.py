"""Shared fixtures: the checkout, the `ptlab` CLI built from it, and a runner for it.

Every test here compares the module with the CLI run as a subprocess on the same inputs,
so the CLI must be built (`cargo build --release --features mpi --bins`, as scripts/test
does before scripts/python-tests); PTLAB_CLI points at another binary.
"""
import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CORNELL = ROOT / "data" / "scenes" / "cornell-box" / "scene.xml"


@pytest.fixture(scope="session")
def root():
    return ROOT


@pytest.fixture(scope="session")
def cli_path():
    exe = Path(os.environ.get("PTLAB_CLI", ROOT / "target" / "release" / "ptlab"))
    if not exe.is_file():
        pytest.fail(f"{exe} not built: run `cargo build --release --bins` first (or set PTLAB_CLI)")
    return exe


@pytest.fixture(scope="session")
def cli(cli_path):
    """cli(*args) → CompletedProcess (text); check=False so tests can look at failures."""

    def run(*args, check=True):
        p = subprocess.run([str(cli_path), *map(str, args)], capture_output=True, text=True, cwd=ROOT)
        if check and p.returncode != 0:
            raise AssertionError(f"ptlab {' '.join(map(str, args))} failed:\n{p.stderr}")
        return p

    return run


@pytest.fixture(scope="session")
def cli_json(cli):
    return lambda *args: json.loads(cli(*args).stdout)


@pytest.fixture(scope="session")
def cornell():
    return CORNELL
