"""Two processes on one run directory, and runs killed at random moments (issue 19).

Concurrency (``--trials`` per mode): two ``cdem compress`` on one ``-o``,

- ``at-once``: started together;
- ``at-once-resume``: both ``--resume`` together, on a run killed after a checkpoint;
- ``staggered``: the second started once the first has written ``run.h5``;
- ``staggered-resume``: the second a ``--resume`` once the first has a checkpoint (if
  the first has finished by the time the second takes the directory, the second says
  "finished already" and changes nothing: that counts as the other's refusal).

In every trial exactly one process must own the run (exit 0), the other exit 2 with one
line, and the owner's ``stress_strain.csv`` must equal the uninterrupted run's byte for
byte.

Faults (``--kills``): a compression killed with SIGKILL at a random moment of its run,
then the documented way forward until it finishes: ``--resume`` (or ``--restart`` when
the message says the run stopped before its first checkpoint), each of which may be
killed again at a random moment. The final table must equal the uninterrupted one.

    python scripts/stress_concurrency.py --trials 20 --kills 50 -o docs/reliability-runs.md
"""

from __future__ import annotations

import argparse
import platform
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CONFIG = """name: stress
seed: 3
packing: {n_particles: 40, phi: 0.8}
cohesion: {z: 6.0}
contact: {mu_pp: 0.3, mu_pw: 0.5}
solver: {dt: 0.1, tol: 1.0e-4, max_iter: 200}
compression: {velocity: 2.5e-4, eps_max: 0.05, stop_fraction: 0.0, record_every: 20,
              snapshot_every: 400, checkpoint_every: 300, max_steps: 3000}
"""


def command(root: Path, out: Path, *extra) -> list[str]:
    return [sys.executable, "-m", "cdem.cli", "compress", str(root / "c.yaml"), "--sample",
            str(root / "sample.h5"), "-o", str(out), "-q", *extra]


def spawn(args):
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for(path: Path, proc, timeout=120.0) -> bool:
    t0 = time.time()
    while not path.exists():
        if proc.poll() is not None or time.time() - t0 > timeout:
            return False
        time.sleep(0.01)
    return True


def refused_once(proc, err: str) -> bool:
    lines = [line for line in err.splitlines() if line.strip()]
    return proc.returncode == 2 and len(lines) == 1 and "Traceback" not in lines[0]


def interrupted(root: Path, out: Path) -> None:
    """A run of ``out`` killed after its first checkpoint."""
    proc = spawn(command(root, out))
    wait_for(out / "checkpoint.pkl", proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait()


def trial(root: Path, mode: str, work: Path, reference: bytes) -> tuple[bool, str]:
    out = work / "run"
    if mode == "at-once":
        a, b = spawn(command(root, out)), spawn(command(root, out))
    elif mode == "at-once-resume":
        interrupted(root, out)
        a, b = spawn(command(root, out, "--resume")), spawn(command(root, out, "--resume"))
    elif mode == "staggered":
        a = spawn(command(root, out))
        wait_for(out / "run.h5", a)
        b = spawn(command(root, out))
    else:  # staggered-resume: a --resume while the first run is alive
        a = spawn(command(root, out))
        wait_for(out / "checkpoint.pkl", a)
        b = spawn(command(root, out, "--resume"))
    errs = {}
    for p in (a, b):
        errs[p] = p.communicate()[1]
    # a --resume that started after the first run finished finds nothing to do: exit 0,
    # "finished already", no file changed
    late = [p for p in (a, b) if p.returncode == 0 and "finished already" in errs[p]]
    owners = [p for p in (a, b) if p.returncode == 0 and p not in late]
    others = [p for p in (a, b) if p.returncode != 0]
    if len(owners) != 1 or len(others) + len(late) != 1:
        return False, f"exit codes {a.returncode}, {b.returncode}"
    if others and not refused_once(others[0], errs[others[0]]):
        return False, f"the other process: exit {others[0].returncode}"
    same = (out / "stress_strain.csv").read_bytes() == reference
    return same, "ok" if same else "the owner's table differs from the uninterrupted one"


def faulted(root: Path, work: Path, reference: bytes, rng, run_time: float):
    """Kill at random moments until the run finishes; returns (equal, kills, commands)."""
    out = work / "run"
    args, kills, commands = command(root, out), 0, 0
    while True:
        proc = spawn(args)
        commands += 1
        delay = rng.uniform(0.0, run_time)
        try:
            proc.wait(timeout=delay)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGKILL)
            proc.wait()
            kills += 1
        else:
            if proc.returncode == 0:
                break
            message = proc.stderr.read()
            if proc.returncode != 2:
                return False, kills, commands, f"exit {proc.returncode}: {message[-200:]}"
        # The documented way forward: --resume, or --restart when the run stopped
        # before its first checkpoint (the refusal of --resume says so).
        if (out / "checkpoint.pkl").exists():
            args = command(root, out, "--resume")
        elif (out / "run.h5").exists():
            args = command(root, out, "--restart")
        else:
            args = command(root, out)
        if kills > 20:
            return False, kills, commands, "no progress after 20 kills"
    same = (out / "stress_strain.csv").read_bytes() == reference
    return same, kills, commands, "ok" if same else "table differs"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--kills", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("-o", "--out", type=Path)
    args = ap.parse_args()
    rng = random.Random(args.seed)
    lines = [f"Generated by `python scripts/stress_concurrency.py --trials {args.trials} "
             f"--kills {args.kills}` on {platform.machine()}, {time.strftime('%Y-%m-%d %H:%M')}"
             " (the 40-pentagon run of the script's CONFIG, 3000 steps, a checkpoint every "
             "300).", ""]
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "c.yaml").write_text(CONFIG, encoding="utf-8")
        subprocess.run([sys.executable, "-m", "cdem.cli", "pack", str(root / "c.yaml"), "-o",
                        str(root / "p"), "-q"], check=True)
        (root / "p" / "sample.h5").rename(root / "sample.h5")
        t0 = time.time()
        subprocess.run(command(root, root / "ref"), check=True)
        run_time = time.time() - t0
        reference = (root / "ref" / "stress_strain.csv").read_bytes()
        lines += [f"Uninterrupted run: {run_time:.1f} s.", "", "## Two processes on one "
                  "directory", "", "| mode | trials | one owner, the other refused, table "
                  "identical | failures |", "|---|---|---|---|"]
        for mode in ("at-once", "at-once-resume", "staggered", "staggered-resume"):
            good, bad = 0, []
            for k in range(args.trials):
                work = root / f"{mode}-{k}"
                work.mkdir()
                ok, why = trial(root, mode, work, reference)
                good += ok
                if not ok:
                    bad.append(why)
                print(mode, k, why, flush=True)
            why = "; ".join(sorted(set(bad))) or "-"
            lines.append(f"| {mode} | {args.trials} | {good} | {why} |")
        lines += ["", "## Killed at random moments", ""]
        equal, total_kills, total_commands, bad = 0, 0, 0, []
        for k in range(args.kills):
            work = root / f"fault-{k}"
            work.mkdir()
            ok, kills, commands, why = faulted(root, work, reference, rng, run_time)
            equal += ok
            total_kills += kills
            total_commands += commands
            if not ok:
                bad.append(why)
            print("fault", k, kills, why, flush=True)
        lines += [f"{args.kills} runs, {total_kills} kills (SIGKILL at a moment drawn uniformly "
                  f"over the run's duration), {total_commands} commands in all; final table "
                  f"equal to the uninterrupted one: {equal} of {args.kills}"
                  + (f"; failures: {'; '.join(sorted(set(bad)))}" if bad else "") + ".", ""]
    text = "\n".join(lines)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
