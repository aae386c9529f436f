"""The experiments of ``experiments/`` as functions.

    >>> rows = ptlab.experiments.convergence(profile="quick", out="/tmp/conv")

Each function runs the experiment's own binary (``target/release/<name>`` of the ptlab
checkout, what ``scripts/experiments`` runs) with ``--profile``, ``--out`` and ``--config``,
then returns the rows of its main CSV, ``<out>/results/<experiment>/<profile>.csv``, as a
pandas DataFrame when pandas is importable and as a list of dicts (numbers converted)
otherwise. ``table="slopes"`` returns ``<profile>_slopes.csv`` instead, and so on.

Why the binaries and not a copy of them: an experiment is more than a loop over renders —
resumable CSVs, provenance JSON, config guards, fitted slopes and figures — and all of it
lives in ``experiments/``. Running that code is the only way the Python result cannot
drift from the committed results and the report. The experiments read their configs and
the Mitsuba references from the checkout (``experiments/configs``, ``data/references``),
so they need one anyway: ``root`` (default: found upwards from the current directory, or
``PTLAB_ROOT``) and its release binaries (``cargo build --release --bins``;
``PTLAB_BIN_DIR`` points elsewhere).
"""

from __future__ import annotations

import csv
import os
import subprocess
from pathlib import Path
from typing import Any, List, Optional, Sequence, Union

PathLike = Union[str, "os.PathLike[str]"]

#: Experiment binary → (results folder, default table suffix).
EXPERIMENTS = {
    "convergence": ("convergence", ""),
    "property-a": ("property_a", ""),
    "scaling": ("scaling", ""),
    "interactive": ("interactive", ""),
    "simulate": ("simulate", "scaling"),
    "peers": ("peers", ""),
    "rays": ("rays", ""),
}


def find_root(start: Optional[PathLike] = None) -> Path:
    """The ptlab checkout: ``PTLAB_ROOT``, else the first directory upwards from ``start``
    (default: the current directory) holding ``Cargo.toml`` and ``data/references`` — the
    rule the experiment binaries use."""
    env = os.environ.get("PTLAB_ROOT")
    if env and start is None:
        return Path(env).resolve()
    d = Path(start or os.getcwd()).resolve()
    for p in (d, *d.parents):
        if (p / "Cargo.toml").is_file() and (p / "data" / "references").is_dir():
            return p
    raise FileNotFoundError(
        f"not inside the ptlab checkout (no Cargo.toml + data/references above {d}); "
        "pass root= or set PTLAB_ROOT"
    )


def _binary(root: Path, name: str) -> Path:
    bin_dir = Path(os.environ.get("PTLAB_BIN_DIR", root / "target" / "release"))
    exe = bin_dir / name
    if not exe.is_file():
        raise FileNotFoundError(
            f"{exe}: experiment binary not built; run `cargo build --release --bins` in {root} "
            "(or set PTLAB_BIN_DIR)"
        )
    return exe


def _number(v: str) -> Any:
    for t in (int, float):
        try:
            return t(v)
        except ValueError:
            pass
    return v


def read_table(path: PathLike, as_dataframe: Optional[bool] = None) -> Any:
    """A results CSV as a DataFrame (pandas importable, unless ``as_dataframe=False``) or a
    list of dicts with numeric fields converted."""
    if as_dataframe is not False:
        try:
            import pandas as pd
        except ImportError:
            if as_dataframe:
                raise
        else:
            return pd.read_csv(path)
    with open(path, newline="") as f:
        return [{k: _number(v) for k, v in row.items()} for row in csv.DictReader(f)]


def results_path(
    name: str, profile: str = "quick", out: Optional[PathLike] = None, table: Optional[str] = None,
    root: Optional[PathLike] = None,
) -> Path:
    """``<out>/results/<experiment>/<profile>[_<table>].csv`` of experiment ``name``."""
    folder, default = EXPERIMENTS[name]
    base = Path(out) if out is not None else find_root(root) / "reports"
    suffix = default if table is None else table
    return base / "results" / folder / (f"{profile}_{suffix}.csv" if suffix else f"{profile}.csv")


def run(
    name: str,
    profile: str = "quick",
    out: Optional[PathLike] = None,
    config: Optional[PathLike] = None,
    table: Optional[str] = None,
    root: Optional[PathLike] = None,
    args: Sequence[str] = (),
    as_dataframe: Optional[bool] = None,
    quiet: bool = False,
) -> Any:
    """Run experiment ``name`` (a binary of ``experiments/``: convergence, property-a,
    scaling, interactive, simulate, peers, rays) and return the rows of its table.

    ``out`` is the binary's ``--out`` (default ``<root>/reports``, the committed results,
    as the binary's own default; pass a scratch directory for a private run), ``config``
    its ``--config`` (a TOML of profiles; default ``experiments/configs/<name>.toml``),
    ``args`` further flags. The run resumes from the rows already in ``out`` (as the
    binaries do). Raises ``subprocess.CalledProcessError`` when the experiment fails
    (its stderr is in the exception and, unless ``quiet``, on this process's stderr)."""
    if name not in EXPERIMENTS:
        raise ValueError(f"unknown experiment `{name}` (have: {', '.join(EXPERIMENTS)})")
    r = find_root(root)
    cmd = [str(_binary(r, name)), "--profile", profile]
    out_dir = Path(out).resolve() if out is not None else r / "reports"
    cmd += ["--out", str(out_dir)]
    if config is not None:
        cmd += ["--config", str(Path(config).resolve())]
    cmd += list(args)
    p = subprocess.run(cmd, cwd=r, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        if not quiet:
            print(p.stderr, end="", file=__import__("sys").stderr)
        raise subprocess.CalledProcessError(p.returncode, cmd, p.stdout, p.stderr)
    return read_table(results_path(name, profile, out_dir, table, r), as_dataframe)


def convergence(profile: str = "quick", out: Optional[PathLike] = None, **kw: Any) -> Any:
    """MSE vs spp against the Mitsuba references (``experiments/convergence.rs``): rows
    scene, sampler, seed, spp, mse, relmse, mse_corrected, wall_s, width, height,
    sampler_desc, git_commit. ``table="slopes"``: the fitted log-log slopes. Keyword
    arguments as ``run``."""
    return run("convergence", profile, out, **kw)


def property_a(profile: str = "quick", out: Optional[PathLike] = None, **kw: Any) -> Any:
    """Error vs spp for Sobol dimension sets with and without property A
    (``experiments/property_a.rs``); ``table="prefixes"`` / ``"slopes"``."""
    return run("property-a", profile, out, **kw)


def scaling(profile: str = "quick", out: Optional[PathLike] = None, **kw: Any) -> Any:
    """Scheduler scaling over threads and MPI ranks (``experiments/scaling.rs``);
    ``table="summary"`` / ``"slopes"``."""
    return run("scaling", profile, out, **kw)


def interactive(profile: str = "quick", out: Optional[PathLike] = None, **kw: Any) -> Any:
    """Interactive frame latency (``experiments/interactive.rs``); ``table="summary"``."""
    return run("interactive", profile, out, **kw)


def simulate(profile: str = "quick", out: Optional[PathLike] = None, **kw: Any) -> Any:
    """Simulated schedulers at 1…1024 nodes (``experiments/simulate.rs``); the default
    table is ``<profile>_scaling.csv``, ``table="below90"`` the other."""
    return run("simulate", profile, out, **kw)


def peers(profile: str = "quick", out: Optional[PathLike] = None, **kw: Any) -> Any:
    """Throughput and equal-error comparison with Mitsuba 3 (``experiments/peers.rs``);
    ``table="ratios"`` / ``"equal_error"`` / ``"time_to_error"``."""
    return run("peers", profile, out, **kw)


def rays(profile: str = "quick", out: Optional[PathLike] = None, **kw: Any) -> Any:
    """In-render vs raw BVH traversal rates (``experiments/rays.rs``); ``table="summary"``."""
    return run("rays", profile, out, **kw)


__all__: List[str] = [
    "EXPERIMENTS", "convergence", "find_root", "interactive", "peers", "property_a",
    "rays", "read_table", "results_path", "run", "scaling", "simulate",
]
