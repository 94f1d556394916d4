"""The commit a report names: ``git rev-parse --short HEAD`` of a tree, or "unknown"."""

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def commit(tree: Path = ROOT) -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=tree, text=True,
                              capture_output=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
