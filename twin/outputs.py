"""Writing result folders atomically: all files appear together, or none does."""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["atomic_directory", "write_csv", "write_json", "package_versions"]


@contextlib.contextmanager
def atomic_directory(target: Path):
    """Yields a temporary folder beside ``target`` and moves it into place only if the block succeeds.

    An existing ``target`` is replaced at the end; on any error (or Ctrl-C) the temporary folder is
    removed and ``target`` is left as it was, so a failed run leaves nothing half-written.
    """
    target = Path(target).resolve()
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    try:
        yield staging
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old.", dir=target.parent))
            os.replace(target, old / "previous")
            os.replace(staging, target)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(staging, target)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


def _plain(value):
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, (np.floating, float)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def write_json(path: Path, data: dict) -> None:
    """Writes ``data`` as indented JSON (numpy scalars converted, non-finite numbers as null)."""
    Path(path).write_text(json.dumps(_plain(data), indent=2) + "\n")


def write_csv(path: Path, rows: list[dict], columns) -> None:
    """Writes rows (dicts) with the given column order; floats with 10 significant digits."""
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        for row in rows:
            writer.writerow([_cell(row[c]) for c in columns])


def _cell(value):
    if isinstance(value, bool) or not isinstance(value, float):
        return value
    return f"{value:.10g}" if math.isfinite(value) else ""


def package_versions() -> dict:
    """Returns the versions of Python and the packages that determine the numbers."""
    import platform

    import matplotlib
    import mujoco
    import scipy

    return {"python": platform.python_version(), "mujoco": mujoco.__version__, "numpy": np.__version__,
            "scipy": scipy.__version__, "matplotlib": matplotlib.__version__}
