"""The commit a report names: ``git rev-parse --short HEAD`` of a tree, or "unknown"; and
the committed tables read back with their commit columns as text."""

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def commit(tree: Path = ROOT) -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=tree, text=True,
                              capture_output=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def commit_columns(path: Path) -> dict:
    """``dtype`` for ``pandas.read_csv`` keeping the columns of the table at ``path`` whose
    names contain "commit" as text: a short hash of digits and one ``e`` (``93e9191``) is
    otherwise read as a number (``inf``)."""
    import pandas as pd

    header = pd.read_csv(path, nrows=0).columns   # (a .csv.gz too)
    return {c: str for c in header if "commit" in c}
