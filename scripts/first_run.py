"""Time a newcomer's first run, as the README gives it, from a fresh clone:

    python scripts/first_run.py [-o docs/first_run.md] [--repo .] [--keep DIR]

In a new temporary directory: ``git clone`` of this repository (its committed HEAD), a new
virtual environment, no Numba cache (the clone has none, and ``NUMBA_CACHE_DIR`` is
unset), then the README's commands, each timed (wall and CPU time of the processes):

1. ``python -m pip install -e ".[test]"``
2. ``cdem compress configs/demo.yaml`` (packs and compresses; the kernels compile here)
3. ``python -m pytest`` (the default suite; it reuses the cache the demo wrote)

It checks the limits of issue 25 (the demo at most ``DEMO_LIMIT_S``, the first README line,
install and demo, at most ``FIRST_LINE_LIMIT_S``, the test suite at most
``PYTEST_LIMIT_S``), prints a table (and writes it with ``-o``) and exits 1 if a limit
is passed. The figures mean something only on an idle machine: the load average before
each command is in the table, and a warning says when it was above ``IDLE_LOAD``.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DEMO_LIMIT_S = 60.0
FIRST_LINE_LIMIT_S = 180.0
PYTEST_LIMIT_S = 240.0
# A one-minute load average above this (per core) means the machine was not idle.
IDLE_LOAD = 0.25


def _timed(cmd, cwd, env, log):
    """Run ``cmd``; returns (exit status, wall s, CPU s of the process and its children,
    the one-minute load average before)."""
    load = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    with open(log, "w") as out:
        status = subprocess.run(cmd, cwd=cwd, env=env, stdout=out, stderr=subprocess.STDOUT,
                                check=False).returncode
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return status, wall, cpu, load


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--out", type=Path, help="write the table (markdown) here too")
    ap.add_argument("--repo", type=Path, default=Path(__file__).resolve().parents[1])
    ap.add_argument("--keep", type=Path, help="work here and keep it (default: a temporary "
                    "directory, removed at the end)")
    args = ap.parse_args()

    work = args.keep or Path(tempfile.mkdtemp(prefix="cdem-first-run-"))
    work.mkdir(parents=True, exist_ok=True)
    clone, venv = work / "cdem", work / "venv"
    commit = subprocess.run(["git", "-C", str(args.repo), "rev-parse", "--short", "HEAD"],
                            capture_output=True, text=True, check=True).stdout.strip()
    subprocess.run(["git", "clone", "--quiet", str(args.repo), str(clone)], check=True)
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CACHE_DIR", "PYTHONPATH", "VIRTUAL_ENV", "CDEM_THREADS")}
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    env["VIRTUAL_ENV"] = str(venv)
    python = str(venv / "bin" / "python")
    steps = [
        ("install", [python, "-m", "pip", "install", "-e", ".[test]"]),
        ("demo", [str(venv / "bin" / "cdem"), "compress", "configs/demo.yaml"]),
        ("pytest", [python, "-m", "pytest", "-q"]),
    ]
    rows, failed = [], False
    for name, cmd in steps:
        status, wall, cpu, load = _timed(cmd, clone, env, work / f"{name}.log")
        rows.append((name, " ".join(Path(cmd[0]).name if k == 0 else c
                                    for k, c in enumerate(cmd)), status, wall, cpu, load))
        if status != 0:
            print(f"{name}: exit {status}, see {work / (name + '.log')}", file=sys.stderr)
            failed = True
            break
    times = {r[0]: r[3] for r in rows}
    checks = []
    if "demo" in times:
        checks.append(("demo (compilation included)", times["demo"], DEMO_LIMIT_S))
        checks.append(("first README line (install + demo)",
                       times["install"] + times["demo"], FIRST_LINE_LIMIT_S))
    if "pytest" in times:
        checks.append(("python -m pytest", times["pytest"], PYTEST_LIMIT_S))
    cores = os.cpu_count() or 1
    busy = max((r[5] for r in rows), default=0.0) > IDLE_LOAD * cores
    lines = ["# First run from a fresh clone (`scripts/first_run.py`)", "",
             f"Commit {commit}; {platform.node()}, {cores} cores, Python "
             f"{platform.python_version()}; {time.strftime('%Y-%m-%d %H:%M')}. "
             "Wall and CPU time (user + system, the command and its children), the "
             "one-minute load average before the command.", "",
             "| command | exit | wall [s] | CPU [s] | load before |",
             "| --- | --- | --- | --- | --- |"]
    lines += [f"| `{cmd}` | {status} | {wall:.1f} | {cpu:.1f} | {load:.2f} |"
              for _, cmd, status, wall, cpu, load in rows]
    lines += ["", "| limit (issue 25) | measured [s] | limit [s] | |", "| --- | --- | --- | --- |"]
    for what, got, limit in checks:
        ok = got <= limit
        failed |= not ok
        lines.append(f"| {what} | {got:.1f} | {limit:.0f} | {'ok' if ok else 'OVER'} |")
    if busy:
        lines += ["", f"Warning: the load average reached more than {IDLE_LOAD} a core; "
                  "these times are not those of an idle machine."]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        args.out.write_text(text, encoding="utf-8")
    if not args.keep:
        shutil.rmtree(work, ignore_errors=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
