"""docs/calibration.md: what ``cdem calibrate`` does and the acceptance experiments of
issue 28, measured through the commands themselves.

    python scripts/calibration_study.py                 # acceptance 1-3: 1000 grains
    python scripts/calibration_study.py --benchmark     # and 4: the granite, 5000 grains
                                                        # (pentagons, then convex grains)
    python scripts/calibration_study.py --quick         # 200 grains, a few runs: a check

Expected cost on the idle two-core machine (two single-threaded workers): 1-3 are about
70 compressions of 1000 grains (130 at most, the budgets spent), some 10 s each, and
four packings of 40 s: 15-30 minutes. 4 adds two calibrations of 12-30 compressions of
5000 grains each (the pentagons', then the octagons', with their packings).

1. **Linearity.** One packing of ``configs/calibration/blind-1000.yaml`` compressed at
   the start point, at E and sigma_r doubled with the loading scaled (dt / sqrt 2,
   V_c sqrt 2: the same run in another stress unit) and not scaled, at E doubled alone
   and sigma_r halved alone (quasi-static loading: V_c ~ sigma_r / E^1/2, eps_max ~
   sigma_r / E), and sigma_r halved at the config's V_c. Table: E_M / E, peak /
   sigma_r, nu_M, the loading time in elastic-wave transits.
2. **Blind recovery.** Three hidden parameter sets (the third with R_over_r free too)
   compressed on the calibration's own packings (seeds 1-3, the calibration's loading);
   their mean E_M, nu_M and peak are the targets of ``cdem calibrate`` from the config's
   start (tolerances 2 %, 0.01, 3 %; at most 30 compressions). Then both parameter sets
   on an unseen packing (seed 11). Verdicts: targets met, runs <= 30, minutes <= 15
   (wall time on this machine: run it idle), E and sigma_r within 10 %, the unseen
   packing within 5 % (E_M), 8 % (peak), 0.02 (nu_M). The packing spread (over the
   hidden sets' replicates) and the tolerance it allows for n replicates.
3. **Reach and bad input.** A Poisson ratio of 0.45 (exit 1, one line, within its
   budget); a bad target and a bad key (exit 2, one line, nothing written).
4. **Physical units** (``--benchmark``): ``configs/calibration/granite.yaml`` (the
   5000-grain benchmark material in MPa) to Lac du Bonnet granite, E 69 GPa, nu 0.26,
   UCS 200 MPa. Each compression is a benchmark run (about 190 000 steps, 4 minutes on
   one thread here), so 12-30 of them on two workers take 25-60 minutes, plus three
   packings (about 5 minutes each, two at a time); ``--samples DIR`` links packed
   benchmark samples (a sweep directory of configs/paper/ holding seeds 1-3) instead.
   The pentagons reach nu_M 0.14-0.17 only, so the same targets are then calibrated on
   ``configs/calibration/granite-convex.yaml`` (random convex octagons of elongation 2,
   whose nu_M is about 0.26 at the reference paste: docs/shapes.md).

``--quick`` runs 1-3 at 200 grains (two replicates, small budgets) and the granite at
200 grains: it shows that the script and the commands work, not the acceptance. Work
goes to ``--work`` (default ``runs/calibration-study``); every step resumes (finished
sweeps and calibrations are read back), so a second call only runs what is missing.
Figures go to ``docs/figures/calibration/``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import yaml
from _git import commit, commit_columns

from cdem import __version__
from cdem.calibrate import DEFAULT_FREE, make_plan
from cdem.spec import apply_override, read_yaml_mapping

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs" / "calibration"
FIGURES = ROOT / "docs" / "figures" / "calibration"
BLIND = CONFIGS / "blind-1000.yaml"
GRANITE = CONFIGS / "granite.yaml"
GRANITE_CONVEX = CONFIGS / "granite-convex.yaml"
METRICS = ("E_M", "nu_M", "peak_stress")
TOLS = {"E_M": 0.02, "nu_M": 0.01, "peak_stress": 0.03}
HIDDEN = (
    ("blind-1", {"cohesion.E": 1.6, "cohesion.sigma_r": 8.0e-3, "cohesion.nu": 0.15},
     DEFAULT_FREE),
    ("blind-2", {"cohesion.E": 0.7, "cohesion.sigma_r": 3.0e-3, "cohesion.nu": 0.35},
     DEFAULT_FREE),
    ("blind-3", {"cohesion.E": 1.3, "cohesion.sigma_r": 6.0e-3, "cohesion.nu": 0.25,
                 "cohesion.R_over_r": 0.6}, (*DEFAULT_FREE, "cohesion.R_over_r")),
)
UNSEEN_SEED = 11
# Acceptance (issue 28): recovery of E and sigma_r, agreement on an unseen packing,
# the budget of compressions and minutes.
RECOVERY = 0.10
UNSEEN = {"E_M": 0.05, "peak_stress": 0.08, "nu_M": 0.02}
MAX_RUNS, MAX_MINUTES = 30, 15.0
GRANITE_TARGETS = ("E_M=69GPa", "nu_M=0.26", "peak_stress=200MPa")
UNREACHABLE_NU = 0.45


def cdem(*args, log: Path) -> tuple[int, str, float]:
    """``cdem ARGS`` in a subprocess (stderr appended to ``log``): exit status, stderr,
    wall seconds."""
    env = {k: v for k, v in os.environ.items() if k != "DASK_SCHEDULER_ADDRESS"}
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "cdem.cli", *map(str, args)], text=True,
                          capture_output=True, env=env)
    seconds = time.perf_counter() - t0
    with log.open("a", encoding="utf-8") as f:
        f.write(f"$ cdem {' '.join(map(str, args))}\n{proc.stderr}\n[exit {proc.returncode}, "
                f"{seconds:.0f} s]\n")
    return proc.returncode, proc.stderr, seconds


def base_data(config: Path, overrides: list[str]) -> dict:
    data = read_yaml_mapping(config)
    for o in overrides:
        apply_override(data, o)
    return data


def link_samples(sources: list[Path], out: Path) -> None:
    """Hard-link every ``samples/<id>/sample.h5`` of the directories ``sources`` into
    ``out/samples/`` (cdem reuses a sample named by its packing id)."""
    for src in sources:
        for sample in Path(src).glob("samples/*/sample.h5"):
            dst = out / "samples" / sample.parent.name / "sample.h5"
            if not dst.exists():
                dst.parent.mkdir(parents=True, exist_ok=True)
                try:
                    os.link(sample, dst)
                except OSError:
                    shutil.copy2(sample, dst)


def sweep(name: str, base: dict, grid: dict, replicates: int, work: Path, workers: int,
          samples: list[Path], log: Path) -> pd.DataFrame:
    """A ``cdem sweep`` of an inline base; its results.csv (ok rows)."""
    work.mkdir(parents=True, exist_ok=True)
    path = work / f"{name}.yml"
    path.write_text(yaml.safe_dump({"name": name, "base": base, "grid": grid,
                                    "replicates": replicates}, sort_keys=False))
    out = work / name
    link_samples(samples, out)
    rc, err, _ = cdem("sweep", path, "-o", out, "--workers", workers, "-q", log=log)
    if rc != 0:
        raise SystemExit(f"cdem sweep {path} failed (exit {rc}): {err.strip()[-400:]}")
    df = pd.read_csv(out / "results.csv")
    return df[df.status == "ok"]


def calibrate(config: Path, out: Path, targets: list[str], free, tols: dict, replicates: int,
              max_runs: int, overrides: list[str], workers: int, samples: list[Path],
              log: Path) -> dict:
    """``cdem calibrate`` (resumed when ``out`` holds one); its outcome, table, wall
    time (of this call: a resumed one counts its last session only)."""
    args = [config, *[a for t in targets for a in ("--target", t)],
            "--free", ",".join(free), *[a for k, v in tols.items() for a in ("--tol", f"{k}={v}")],
            "--replicates", replicates, "--max-runs", max_runs, "--workers", workers,
            *[a for o in overrides for a in ("--set", o)], "-o", out, "-q"]
    if (out / "calibration.json").exists():
        args.append("--resume")
    link_samples(samples, out)
    rc, err, seconds = cdem("calibrate", *args, log=log)
    state = json.loads((out / "calibration.json").read_text())
    return {"rc": rc, "stderr": err.strip(), "seconds": seconds, "state": state,
            "table": pd.read_csv(out / "calibration.csv"), "out": out,
            "resumed": "--resume" in map(str, args)}


def transits(row, sample: Path) -> float:
    """The loading time to the peak in elastic-wave transits of the sample's height:
    t_peak sqrt(E_M / rho) / H0 (rho = N / (W H), the grains' mean mass being 1)."""
    import h5py

    with h5py.File(sample, "r") as f:
        x0, y0, x1, y1 = (float(v) for v in f["box/faces"][()])
    w, h = x1 - x0, y1 - y0
    rho = row["n_particles"] / (w * h)
    return row["peak_step"] * row["dt"] * math.sqrt(row["E_M"] / rho) / h


# -- 1. linearity ----------------------------------------------------------------------------

def linearity(work, overrides, workers, samples, log) -> tuple[pd.DataFrame, list[str]]:
    plan = make_plan(BLIND, ["E_M=1"], free=["cohesion.E,cohesion.sigma_r"], replicates=1,
                     overrides=overrides)
    base = plan.point_config({"cohesion.E": 1.0, "cohesion.sigma_r": 5e-3})
    cases = [
        ("start", {"cohesion.E": 1.0, "cohesion.sigma_r": 5e-3}, True),
        ("E, sigma_r x 2, loading scaled", {"cohesion.E": 2.0, "cohesion.sigma_r": 1e-2}, True),
        ("E, sigma_r x 2, loading of the config", {"cohesion.E": 2.0,
                                                   "cohesion.sigma_r": 1e-2}, False),
        ("E x 2, quasi-static", {"cohesion.E": 2.0, "cohesion.sigma_r": 5e-3}, True),
        ("sigma_r / 2, quasi-static", {"cohesion.E": 1.0, "cohesion.sigma_r": 2.5e-3}, True),
        ("sigma_r / 2, loading of the config", {"cohesion.E": 1.0,
                                                "cohesion.sigma_r": 2.5e-3}, False),
    ]
    keys = ["cohesion.E", "cohesion.sigma_r", "solver.dt", "compression.velocity",
            "compression.eps_max"]
    points = []
    for _, values, scaled in cases:
        data = plan.point_config(values) if scaled else {**base, "cohesion": {
            **base["cohesion"], "E": values["cohesion.E"],
            "sigma_r": values["cohesion.sigma_r"]}}
        points.append([data["cohesion"]["E"], data["cohesion"]["sigma_r"], data["solver"]["dt"],
                       data["compression"]["velocity"], data["compression"]["eps_max"]])
    df = sweep("linearity", base, {", ".join(keys): points}, 1, work, workers, samples, log)
    out = work / "linearity"
    rows = []
    for (label, _, _), p in zip(cases, points, strict=True):
        r = df[np.isclose(df["cohesion.E"], p[0]) & np.isclose(df["cohesion.sigma_r"], p[1])
               & np.isclose(df["solver.dt"], p[2]) & np.isclose(df["compression.velocity"], p[3])]
        if r.empty:
            continue
        r = r.iloc[0]
        sample = next((out / "samples").glob("*/sample.h5"))
        rows.append({"case": label, "E": p[0], "sigma_r": p[1], "dt": p[2], "V_c": p[3],
                     "eps_max": p[4], "E_M": r.E_M, "E_M / E": r.E_M / p[0], "nu_M": r.nu_M,
                     "peak": r.peak_stress, "peak / sigma_r": r.peak_stress / p[1],
                     "peak_strain": r.peak_strain, "steps": int(r.steps),
                     "transits": transits(r, sample)})
    table = pd.DataFrame(rows)
    notes = []
    if len(table) == len(cases):
        a, b, c = table.iloc[0], table.iloc[1], table.iloc[2]
        d, e, f = table.iloc[3], table.iloc[4], table.iloc[5]
        notes += [
            f"E and sigma_r doubled with the loading scaled: E_M x {b.E_M / a.E_M:.7f}, peak x "
            f"{b.peak / a.peak:.7f}, nu_M {b.nu_M - a.nu_M:+.1e}, the same "
            f"{'steps' if b.steps == a.steps else 'number of steps? no: ' + str(b.steps)}: "
            "the same run in another stress unit (exact up to rounding).",
            f"Doubled at the config's loading (the run twice as slow in wave transits, dt "
            f"coarser against the bonds): E_M {100 * (c.E_M / b.E_M - 1):+.2f} %, peak "
            f"{100 * (c.peak / b.peak - 1):+.2f} % from the scaled run.",
            f"E doubled alone (quasi-static): E_M / E {d['E_M / E']:.4f} against "
            f"{a['E_M / E']:.4f} ({100 * (d['E_M / E'] / a['E_M / E'] - 1):+.2f} %), peak / "
            f"sigma_r {d['peak / sigma_r']:.3f} against {a['peak / sigma_r']:.3f}: E_M is "
            "linear in E to that, the peak follows sigma_r / E.",
            f"sigma_r halved (quasi-static): peak / sigma_r {e['peak / sigma_r']:.3f} against "
            f"{a['peak / sigma_r']:.3f} "
            f"({100 * (e['peak / sigma_r'] / a['peak / sigma_r'] - 1):+.2f} %), "
            f"E_M {100 * (e.E_M / a.E_M - 1):+.2f} %; at the config's V_c (half the "
            f"transits, {f.transits:.0f}): peak {100 * (f.peak / e.peak - 1):+.2f} %, E_M "
            f"{100 * (f.E_M / e.E_M - 1):+.2f} % from the quasi-static run.",
        ]
    return table, notes


# -- 2. blind recovery ------------------------------------------------------------------------

def blind(work, overrides, replicates, max_runs, workers, samples, log, sets):
    results = []
    for name, hidden, free in sets:
        plan = make_plan(BLIND, ["E_M=1"], free=[",".join(free)], replicates=replicates,
                         overrides=overrides)
        data = plan.point_config(hidden)
        df = sweep(f"{name}-hidden", data, {}, replicates, work, workers, samples, log)
        if len(df) < replicates:
            raise SystemExit(f"{name}: hidden runs failed")
        targets = {m: float(df[m].mean()) for m in METRICS}
        spread = {m: df[m] for m in METRICS}
        shared = [work / f"{name}-hidden"] + samples
        cal = calibrate(BLIND, work / f"{name}-cal", [f"{m}={v!r}" for m, v in targets.items()],
                        free, TOLS, replicates, max_runs, overrides, workers, shared, log)
        best = cal["state"]["outcome"]["best"]
        table = cal["table"]
        row = table[table.point == best].iloc[0] if best is not None else None
        found = {k: float(row[k]) for k in hidden} if row is not None else {}
        # the unseen packing: hidden and calibrated parameters on one sample
        unseen = {}
        if row is not None:
            calibrated = yaml.safe_load((work / f"{name}-cal" / "calibrated.yaml").read_text())
            grid = {"seed": [UNSEEN_SEED]}
            h = sweep(f"{name}-unseen-hidden", data, grid, 1, work, workers, samples, log)
            c = sweep(f"{name}-unseen-calibrated", calibrated, grid, 1, work, workers,
                      [work / f"{name}-unseen-hidden"] + samples, log)
            if len(h) and len(c):
                unseen = {m: (float(h[m].iloc[0]), float(c[m].iloc[0])) for m in METRICS}
        shutil.copy(work / f"{name}-cal" / "calibration.png", FIGURES / f"{name}.png")
        results.append({"name": name, "hidden": hidden, "free": free, "targets": targets,
                        "spread": spread, "cal": cal, "found": found, "unseen": unseen,
                        "runs": int(table.run_id.nunique()), "best": row})
    return results


# -- 3. reach and bad input --------------------------------------------------------------------

def reach(work, overrides, replicates, max_runs, workers, samples, log, targets):
    out = work / "unreachable"
    t = dict(targets)
    t["nu_M"] = UNREACHABLE_NU
    cal = calibrate(BLIND, out, [f"{m}={v!r}" for m, v in t.items()], DEFAULT_FREE, TOLS,
                    replicates, max_runs, overrides, workers, samples, log)
    bad = []
    for args in (["--target", "E_m=1"], ["--target", "E_M=1", "--free", "cohesion.section"],
                 ["--target", "nu_M=-0.1"]):
        target = work / "bad-input"
        rc, err, _ = cdem("calibrate", BLIND, *args, "-o", target, log=log)
        bad.append((args, rc, err.strip(), target.exists()))
    return cal, bad


# -- the report --------------------------------------------------------------------------------

def md_table(df: pd.DataFrame, fmt: dict | None = None) -> list[str]:
    fmt = fmt or {}
    lines = ["| " + " | ".join(df.columns) + " |", "|" + "---|" * len(df.columns)]
    for _, r in df.iterrows():
        cells = []
        for c in df.columns:
            v = r[c]
            cells.append(fmt.get(c, "{:.4g}").format(v) if isinstance(v, (int, float, np.number))
                         and not isinstance(v, bool) else str(v))
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def verdict(ok: bool) -> str:
    return "**holds**" if ok else "**misses**"


DESIGN = """\
## The command

```
cdem calibrate CONFIG --target E_M=VALUE --target nu_M=VALUE --target peak_stress=VALUE
               [--free KEY,KEY,...] [--tol 0.02] [--replicates 3] [--max-runs N]
               [--workers N | --scheduler ADDRESS] [-o OUT] [--resume] [--set KEY=VALUE]
```

It searches the free keys (default `cohesion.E`, `cohesion.sigma_r`, `cohesion.nu`; any
float key of the config with `--free`, each optionally `KEY=LO:HI`) for the point whose
compressions, averaged over `--replicates` packings (the seeds seed, seed + 1, ..., as
`cdem sweep`), meet every target within its tolerance: relative (`--tol`, default 2 %;
`--tol peak_stress=0.03` for one target), absolute for `nu_M` (default 0.01). A target is
any numeric metric of `summary.json` but the run's bookkeeping (steps, times, seed).
`OUT` (default `runs/<name>-calibration`) receives `calibrated.yaml` (the config at the
best point, with its loading: `cdem compress OUT/calibrated.yaml` runs its seed again,
to the same numbers), `calibration.csv` (one row per point and replicate: round, point,
kind, the free keys, the seed, the targets' metrics and every other summary metric),
`report.md` (targets, achieved mean, spread and range, the search, the packing spread and
the tolerance it allows, the loading), `calibration.png` (`cdem plot OUT --kind
calibration`), `calibration.json` (the plan and the outcome), and the runs and samples as
`cdem sweep` lays them out. Exit status: 0 every target met; 1 the budget spent (the
best point is written) or a target out of reach (one line naming it and the range the
runs reached); 2 bad input (one line per problem, `--key: message (got value)`,
nothing written).

## Design

**Coordinates and residuals.** Stresses and other positive keys are searched in their
logarithm, `cohesion.nu` in `ln(1 + nu)` (the paste's shear stiffness is `E / (2 (1 +
nu))`; `nu_M` is nearly linear in it), bounded keys (`R_over_r` in [0, 2], friction in
[0, 1], `z` in [3, 6]) as they are; `nu` ranges over [-0.9, 0.49] (the spec allows up to
0.5). Each target's residual is in units of its tolerance, `ln(m / t) / ln(1 + tol)`
(`(m - t) / tol` for `nu_M`), so a least-squares step weighs the targets by their
tolerances and a point is converged when every residual is within one.

**What is known, used exactly.** Scaling `E`, `sigma_r` (and `sigma_r_t`) together by
`lambda`, with the time step divided by `sqrt(lambda)` and the platen speed multiplied by
it, is the same computation in another stress unit: every stress metric scales by
`lambda`, nothing else moves (measured below: 1e-6 and less). When every stress key of the
model is free, the Jacobian's column along that direction is therefore exact (`d ln E_M /
d ln lambda = 1`, `d nu_M / d ln lambda = 0`) and never estimated. Beside it, the model's
known slopes are the prior: `E_M` follows `E` and the peak follows `sigma_r` (slope 1 in
logs; the measured ratios are below). The first round runs the start point and one probe
per free key without a prior (a finite difference of `ln 1.25`, 0.1 in `ln(1 + nu)`,
10 % of a bounded key's range), in parallel; the first step then applies the measured
`E_M / E` and `peak / sigma_r` exactly and the probes' slopes for the rest.

**Steps.** Every later round runs one point (its replicates in parallel): a bounded
Gauss-Newton step (`scipy.optimize.lsq_linear`, a small pull to the best point so that
more keys than targets take the smallest step) from the best point so far, at most a
factor 3 in a log coordinate, 0.5 in `ln(1 + nu)`, half a bounded key's range, halved for
every point run since the best one and kept at most half way to any point that failed.
The Jacobian is refitted each round by weighted least squares on every usable point
(weights `1 / (1 + d^2)`, `d` the distance to the best point in trust steps), pulled to
the prior where the points leave it undetermined: a small local linear surrogate, the
secant updates of all the points at once. The replicates are the same packings at every
point (common random numbers), so the search follows the mean over those packings
smoothly; the packing spread decides how far a calibrated mean carries to other packings
(below).

**Reach.** A target is refused once the runs show it cannot be met: the best point sits
on a bound of every key that moves it in the needed direction and the step cannot
improve it (`nu_M 0.45: out of reach with cohesion.nu in [-0.9, 0.49]: nu_M reached
0.249-0.299` at 200 grains, section 3), or no free key moves it by a tolerance in a
trust step, all of them measured (`phi 0.9: does not respond to ... (measured d phi/d ln
cohesion.E 0, ...)`),
or no step is predicted to improve the worst target (targets reachable alone but not
together). Keys a stall has not measured are probed first. Three failed points in a row
(an instability, a fit without enough rows) end it too.

**Loading.** The decision: the calibration keeps every run as quasi-static as the
config's. A point's loading follows its material, relative to the config and in model
units: `dt ~ E^-1/2` (the bonds' period), `V_c ~ sigma_r / E^1/2` and `eps_max ~ sigma_r
/ E` (the strain to the peak), so that every run takes the config's number of steps and
of elastic-wave transits to its peak, as the strength study at V_c scaled with sigma_r
(`configs/paper/strength-qs.yml`, docs/paper-reproduction.md: at the paper's
fixed V_c, sigma_r = 2e-4 peaks after 8.8 transits and its E_M reads the start's wave).
With `solver.dt: auto` the step is left to the auto choice; a free loading key is not
scaled. `packing.dt` is pinned to the config's packing step so every point packs the
same samples. `calibrated.yaml` carries the scaled loading.

**Resume.** The search is a function of the finished runs' `summary.json` alone: each
round's points follow from the earlier points' values and metrics, the runs are named
by their spec's hash (`runs/<run_id>/`), samples by their packing. `--resume` (the same
config, `--set`, targets, free keys, tolerances and replicates; `--max-runs` may grow)
replays the search over the runs on disk, runs what is missing (a run killed mid-way
continues from its checkpoint) and rewrites `calibration.csv` in the search's order, so a
killed calibration ends with the rows of one never killed
(`tests/regression/test_calibrate.py` kills one with SIGKILL).

## Choices

Where the issue leaves a point open, what the command does:

- The default `OUT` is `runs/<name>-calibration`, beside `runs/<name>` (a compression).
- `calibrated.yaml` is written however the calibration ends (the best point so far),
  its first line saying how it ended; the exit status says whether to trust it.
- Targets must be positive (`nu_M` too: the contract's "non-positive value" is bad
  input); `nu_M` is met within an absolute 0.01, every other target relatively.
- Integer keys (`n_particles`, `n_pts`) and choices (`section`) cannot be free: the
  search moves keys continuously. A key without a start value in the config (`cohesion.z:
  null`) needs `--set`. Keys without a default range (`solver.dt`) need `KEY=LO:HI`.
- The first round always runs its probes, even when the start meets the targets (they
  run in parallel with it).
- The search stops at the first target the runs show out of reach: the other targets
  would not make a calibration.
- `--max-runs` counts compressions (distinct runs); a round that does not fit ends the
  calibration. The default is 10 points' replicates (30).

## Physical units

A config may state a rock's values in physical units: a `units` section (`stress: Pa |
kPa | MPa | GPa`, optional `grain_size_mm`, `density_kg_m3`) makes `cohesion.E`,
`sigma_r` and `sigma_r_t` values in that unit, and stress targets too (`--target
E_M=69GPa` converts). It is converted once, at load: the file's `cohesion.E` is the stress
unit `E_mu` (the model's own definition), so the model runs at `E = 1` with `sigma_r /
E`, the time keys are in the `t0` of that paste, lengths stay in grain diameters `d`;
the spec and its hash are those of the same config in model units
(`configs/calibration/granite.yaml` is `configs/paper/benchmark.yaml` in MPa). The 2D
sample is read as a slab one grain diameter thick in plane stress: a 2D stress (a force
per unit length) times `E_mu` is the rock's stress, `E_M` its Young's modulus, `nu_M` its
Poisson ratio (a plane-strain reading would compare `E_M` with `E / (1 - nu^2)` and `nu_M`
with `nu / (1 - nu)`). With `grain_size_mm` and `density_kg_m3`, the report gives the
sample in mm and `t0 = d sqrt(rho A / E_mu)` in seconds (`A` the mean grain area in `d^2`).
In physical units the model runs in the paste's own units, so points that differ only by
`E` (at the same `sigma_r / E`) are the same runs: the scale direction costs nothing.
"""


def write(args, lin, blind_results, reach_result, granites, out_md: Path):
    c = commit()
    quick = " (QUICK MODE: 200 grains, two replicates: a check of the script, not the " \
            "acceptance)" if args.quick else ""
    cmd = "python scripts/calibration_study.py" + " ".join(
        ["", *(["--quick"] if args.quick else []), *(["--benchmark"] if args.benchmark else [])])
    lines = ["# Calibration (`cdem calibrate`)", "",
             f"Generated by `{cmd}` at commit {c} (cdem {__version__}, "
             f"{platform.machine()}, {time.strftime('%Y-%m-%d %H:%M')}){quick}. The runs "
             f"are in `{args.work}`; every number below is read from them.", "",
             DESIGN]
    lines += ["## 1. Linearity and the loading", "",
              f"One packing (seed 1) of `configs/calibration/blind-1000.yaml`"
              f"{' at 200 grains' if args.quick else ''}, compressed six times. "
              "transits: the loading time to the peak in elastic-wave transits of the "
              "sample's height.", ""]
    table, notes = lin
    if len(table):
        lines += md_table(table, {"steps": "{:.0f}", "transits": "{:.0f}"}) + [""]
        lines += [f"- {x}" for x in notes] + [""]
    lines += ["## 2. Blind recovery", "",
              f"Hidden parameters compressed on the calibration's packings (seeds 1-"
              f"{args.replicates}, the calibration's loading); the means are the targets "
              f"(tolerances E_M {100 * TOLS['E_M']:g} %, peak {100 * TOLS['peak_stress']:g} %, "
              f"nu_M {TOLS['nu_M']:g}); each calibration starts from the config (E 1, "
              "sigma_r 5e-3, nu 0.25, R/r 1) and is allowed "
              f"{args.max_runs} compressions. Unseen packing: seed {UNSEEN_SEED}, the hidden "
              "and the calibrated parameters on the same sample.", ""]
    rows, spread = [], {m: [] for m in METRICS}
    for r in blind_results:
        cal = r["cal"]
        best = r["best"]
        outcome = cal["state"]["outcome"]
        minutes = working_minutes(cal["state"])
        means = {}
        if best is not None:
            pts = cal["table"][cal["table"].point == outcome["best"]]
            means = {m: float(pts[m].mean()) for m in METRICS}
        met = outcome["status"] == "converged"
        rec = {k: r["found"].get(k, math.nan) / v - 1 for k, v in r["hidden"].items()}
        rec_ok = all(abs(rec[k]) <= RECOVERY for k in ("cohesion.E", "cohesion.sigma_r"))
        un = r["unseen"]
        un_err = {m: (b - a) if m == "nu_M" else b / a - 1 for m, (a, b) in un.items()}
        un_ok = bool(un) and all(abs(un_err[m]) <= UNSEEN[m] for m in METRICS)
        for m in METRICS:
            spread[m] += list(r["spread"][m])
        rows.append({"set": r["name"], "free": ", ".join(k.split(".")[1] for k in r["free"]),
                     "hidden": ", ".join(f"{k.split('.')[1]} {v:g}"
                                         for k, v in r["hidden"].items()),
                     "targets": ", ".join(f"{m} {v:.4g}" for m, v in r["targets"].items()),
                     "calibrated": ", ".join(f"{k.split('.')[1]} {v:.4g}"
                                             for k, v in r["found"].items()),
                     "recovered (E, sigma_r, nu, R/r)": ", ".join(f"{100 * v:+.1f} %"
                                                                   for v in rec.values()),
                     "achieved": ", ".join(f"{m} {100 * (means[m] / r['targets'][m] - 1):+.2f} %"
                                           if m != "nu_M" else
                                           f"nu_M {means[m] - r['targets'][m]:+.4f}"
                                           for m in METRICS) if means else "-",
                     "status": outcome["status"], "runs": r["runs"],
                     "minutes": f"{minutes:.1f}",
                     "unseen packing (hidden -> calibrated)": ", ".join(
                         f"{m} {100 * un_err[m]:+.1f} %" if m != "nu_M" else
                         f"nu_M {un_err[m]:+.3f}" for m in METRICS) if un else "-",
                     "_ok": (met, r["runs"] <= MAX_RUNS, minutes <= MAX_MINUTES, rec_ok, un_ok)})
    if rows:
        df = pd.DataFrame([{k: v for k, v in x.items() if k != "_ok"} for x in rows])
        lines += md_table(df) + [""]
        oks = [x["_ok"] for x in rows]
        lines += ["| acceptance | verdict |", "|---|---|",
                  f"| every target met within its tolerance, every set | "
                  f"{verdict(all(o[0] for o in oks))} |",
                  f"| at most {MAX_RUNS} compressions | {verdict(all(o[1] for o in oks))} |",
                  f"| within {MAX_MINUTES:g} minutes (wall, this machine; only meaningful "
                  f"idle) | {verdict(all(o[2] for o in oks))} |",
                  f"| hidden E and sigma_r recovered within {100 * RECOVERY:g} % | "
                  f"{verdict(all(o[3] for o in oks))} |",
                  f"| unseen packing: E_M within {100 * UNSEEN['E_M']:g} %, peak within "
                  f"{100 * UNSEEN['peak_stress']:g} %, nu_M within {UNSEEN['nu_M']:g} | "
                  f"{verdict(all(o[4] for o in oks))} |", ""]
        for r in blind_results:
            lines += [f"![{r['name']}](figures/calibration/{r['name']}.png)", ""]
        lines += ["### Packing spread and the tolerance it allows", "",
                  f"Over the hidden sets' replicates ({len(spread['E_M'])} compressions, "
                  f"{args.replicates} packings each; the CV of each set, pooled): one "
                  "packing's spread, and the standard error of a mean over n packings. A "
                  "calibration meets its targets on the mean over its own packings; on "
                  "others that mean scatters by about the standard error, so a tolerance "
                  "below about twice it is met on those packings only.", "",
                  "| metric | one packing | n = 1 | n = 3 | n = 5 | n = 10 |",
                  "|---|---|---|---|---|---|"]
        for m in METRICS:
            per_set = [np.asarray(r["spread"][m], float) for r in blind_results]
            if m == "nu_M":
                sd = math.sqrt(np.mean([np.var(v, ddof=1) for v in per_set if len(v) > 1]))
                cells = [f"{sd / math.sqrt(k):.3f}" for k in (1, 3, 5, 10)]
                one = f"sd {sd:.3f}"
            else:
                cv = math.sqrt(np.mean([np.var(v / v.mean(), ddof=1) for v in per_set
                                        if len(v) > 1]))
                cells = [f"{100 * cv / math.sqrt(k):.1f} %" for k in (1, 3, 5, 10)]
                one = f"CV {100 * cv:.1f} %"
            lines.append(f"| {m} | {one} | " + " | ".join(cells) + " |")
        lines += [""]
    cal, bad = reach_result
    outcome = cal["state"]["outcome"]
    lines += ["## 3. Reach and bad input", "",
              f"The first set's targets with nu_M = {UNREACHABLE_NU} (exit {cal['rc']}, "
              f"{cal['table'].run_id.nunique()} compressions of --max-runs {args.max_runs}):",
              "", "```", cal["stderr"], "```", ""]
    ok_reach = (cal["rc"] == 1 and outcome["status"] == "out_of_reach"
                and len(cal["stderr"].splitlines()) == 1)
    lines += [f"One line naming the target and the range reached, exit 1, within its budget: "
              f"{verdict(ok_reach)}.", "", "Bad input:", ""]
    for a, rc, err, written in bad:
        lines += [f"- `cdem calibrate CONFIG {' '.join(a)}`: exit {rc}, "
                  f"{'something written' if written else 'nothing written'}: `{err}`"]
    ok_bad = all(rc == 2 and not w and len(e.splitlines()) == 1 for _, rc, e, w in bad)
    lines += ["", f"Exit 2, one line, nothing written: {verdict(ok_bad)}.", ""]
    lines += ["## 4. A rock in physical units: Lac du Bonnet granite", "",
              "Targets: E 69 GPa, nu 0.26, UCS 200 MPa (D. O. Potyondy and P. A. Cundall, "
              "\"A bonded-particle model for rock\", Int. J. Rock Mech. Min. Sci. 41 (2004) "
              "1329-1364: the laboratory macroproperties of the granite they calibrate to, "
              "69 +- 5.8 GPa, 0.26 +- 0.04, 200 +- 22 MPa), from the benchmark material "
              "(`configs/calibration/granite.yaml`, 5000 grains, in MPa); the benchmark's "
              "pentagons cannot reach nu 0.26 (below), so the same paste on 5000 random "
              "convex octagons of elongation 2 at grain phi 0.75 "
              "(`configs/calibration/granite-convex.yaml`) follows.", ""]
    if not granites:
        lines += ["Not run here (each compression is a 5000-grain benchmark run): "
                  "`python scripts/calibration_study.py --benchmark` runs them (25-60 "
                  "minutes on two workers, idle), or alone:", "", "```",
                  "cdem calibrate configs/calibration/granite.yaml --target E_M=69GPa "
                  "--target nu_M=0.26 --target peak_stress=200MPa --replicates 3 "
                  "--max-runs 30 --workers 2", "```", ""]
    for title, config, granite in granites:
        label = config.stem + (" at 200 grains (--quick)" if args.quick else "")
        gout = granite["out"]
        minutes = working_minutes(granite["state"])
        lines += [f"### {title}", "",
                  f"`cdem calibrate configs/calibration/{config.name} "
                  + " ".join(f"--target {t}" for t in GRANITE_TARGETS) + "`", "",
                  f"{label}: exit {granite['rc']}, "
                  f"{granite['table'].run_id.nunique()} compressions, {minutes:.1f} minutes.",
                  ""]
        if granite["stderr"]:
            lines += ["```", granite["stderr"], "```", ""]
        report = (gout / "report.md").read_text().split("\n## The search")[0]
        body = report.split("![calibration](calibration.png)")[-1].strip()
        lines += [body.replace("## ", "#### "), ""]
        shutil.copy(gout / "calibration.png", FIGURES / f"{config.stem}.png")
        lines += [f"![{config.stem}](figures/calibration/{config.stem}.png)", ""]
        lines += packing_spread_lines(config.stem, gout)
    out_md.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {out_md}")


# A session recorded before sessions counted their compressions: a read-back of every
# run takes seconds, a session that ran compressions longer than this [s].
READ_BACK_S = 60.0


def working_minutes(state: dict) -> float:
    """A calibration's wall time [min]: its sessions that started compressions (a session
    that read every run back, as a rebuild of this report does, counts nothing). Sessions
    recorded before the count: the first, and any later one longer than
    :data:`READ_BACK_S`."""
    total = 0.0
    for k, x in enumerate(state.get("sessions", [])):
        if "compressions_started" in x:
            ran = x["compressions_started"] > 0
        elif "compressions" in x:
            ran = x["compressions"] > 0
        else:
            ran = k == 0 or x["wall_time_s"] > READ_BACK_S
        total += x["wall_time_s"] if ran else 0.0
    return total / 60


def packing_spread_lines(name: str, cal_dir: Path) -> list[str]:
    """The lines on what the packings of calibration ``name`` left, from the committed
    ``docs/data/calibration/<name>-packings.csv`` (``scripts/packing_spread.py``), if any
    and if its runs are those of the calibration in ``cal_dir`` (not under ``--quick``)."""
    path = ROOT / "docs" / "data" / "calibration" / f"{name}-packings.csv"
    if not path.exists() or not (cal_dir / "calibration.csv").exists():
        return []
    t = pd.read_csv(path, dtype={"run_id": str, **commit_columns(path)})
    ours = set(pd.read_csv(cal_dir / "calibration.csv", dtype={"run_id": str}).run_id)
    if t.empty or not set(t.run_id) <= ours:
        return []
    first = t[t.point == t.point.min()]
    lines = [f"#### What the packings left (`{path.relative_to(ROOT)}`)", "",
             f"Written by `{t.command.iloc[0]}` at commit {t.collected_at.iloc[0]}. Each "
             "replicate at the first point: its E_M / E, nu_M and peak / sigma_r; the "
             "press's jams and the largest overlap while packing; the grain pairs within "
             "1e-3 d in the sample; the contacts at 50 % of the peak; the strain of the "
             "sample's middle three fifths over the platens' at half the peak step.", "",
             "| seed | E_M / E | nu_M | peak / sigma_r | jams | largest overlap (d) | pairs "
             "within 1e-3 d | contacts at half the peak | middle strain / platens |",
             "|---|---|---|---|---|---|---|---|---|"]
    for _, r in first.iterrows():
        lines.append(f"| {r.seed} | {r.E_M_over_E:.3f} | {r.nu_M:.3f} | "
                     f"{r.peak_over_sigma_r:.3f} | {r.n_jams} | {r.max_overlap:.4f} | "
                     f"{r['pairs_within_1e-03']} | {r.contacts_half_peak} | "
                     f"{r.middle_strain_over_platens:.3f} |")
    # within each point (the same paste, the packings apart): the near pairs against E_M
    # and nu_M, and whether the packing with the fewest has the lowest nu_M at every point
    corr_e, corr_nu, fewest_lowest = [], [], True
    for _, g in t.groupby("point"):
        if len(g) < 3:
            continue
        corr_e.append(float(np.corrcoef(g["pairs_within_1e-03"], g.E_M_over_E)[0, 1]))
        corr_nu.append(float(np.corrcoef(g["pairs_within_1e-03"], g.nu_M)[0, 1]))
        fewest_lowest &= bool(g.loc[g["pairs_within_1e-03"].idxmin(), "seed"]
                              == g.loc[g.nu_M.idxmin(), "seed"])
    if corr_e:
        lines += ["", f"Within each of the {len(corr_e)} points (the same paste on the "
                  f"{t.seed.nunique()} packings), the pairs within 1e-3 d against E_M / E: "
                  f"correlation {min(corr_e):.3f} to {max(corr_e):.3f}; against nu_M: "
                  f"{min(corr_nu):.3f} to {max(corr_nu):.3f}."]
        if (np.all(np.isfinite(corr_e + corr_nu)) and min(corr_e + corr_nu) > 0.9
                and fewest_lowest):
            lines[-1] += (" The replicates differ by the grain pairs the packing leaves "
                          "within a hair of touching: they close under the load into rigid "
                          "frictional contacts in parallel with the bonds (the contacts at "
                          "half the peak above), so that E_M and nu_M both rise with them; "
                          "at every point the packing with the fewest gives the lowest nu_M.")
    extra = path.with_name(f"{name}-samples.csv")
    if extra.exists():
        packs = pd.concat([first[["seed", "n_jams", "pairs_within_1e-03"]],
                           pd.read_csv(extra)[["seed", "n_jams", "pairs_within_1e-03"]]]
                          ).drop_duplicates("seed").sort_values("seed")
        jam = packs[packs.n_jams > 0]
        clean = packs[packs.n_jams == 0]

        def span(x):
            if not len(x):
                return "none"
            return f"{x.min()}" if x.min() == x.max() else f"{x.min()}-{x.max()}"

        lines += ["", f"{len(packs)} packings of the config (seeds "
                  f"{', '.join(str(v) for v in packs.seed)}; the calibration's and "
                  f"`{extra.relative_to(ROOT)}`): {len(jam)} jammed while packing (seeds "
                  f"{', '.join(str(v) for v in jam.seed) or 'none'}: the walls backed off "
                  f"and compressed again) and left {span(jam['pairs_within_1e-03'])} pairs "
                  f"within 1e-3 d; the {len(clean)} others "
                  f"{span(clean['pairs_within_1e-03'])}."]
        if len(jam) and len(clean) and (jam["pairs_within_1e-03"].max()
                                        < clean["pairs_within_1e-03"].min()):
            lines[-1] += (" The jammed packings stand apart from all the others: a "
                          "replicate that took the jam's path is not a draw from the same "
                          "population, and the spread above overstates the material's.")
    return lines + [""]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", type=Path, default=Path("runs/calibration-study"))
    ap.add_argument("-o", "--out", type=Path, default=ROOT / "docs" / "calibration.md")
    ap.add_argument("--quick", action="store_true", help="200 grains, 2 replicates")
    ap.add_argument("--benchmark", action="store_true", help="also the 5000-grain granite")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--samples", type=Path, action="append", default=[],
                    help="a directory whose samples/<id>/sample.h5 are linked in (repeatable)")
    args = ap.parse_args()
    args.replicates = 2 if args.quick else 3
    args.max_runs = 14 if args.quick else MAX_RUNS
    overrides = ["packing.n_particles=200"] if args.quick else []
    work = args.work
    work.mkdir(parents=True, exist_ok=True)
    FIGURES.mkdir(parents=True, exist_ok=True)
    log = work / "commands.log"
    lin = linearity(work, overrides, args.workers, args.samples, log)
    shared = [work / "linearity"] + args.samples
    sets = HIDDEN[:1] if args.quick else HIDDEN
    results = blind(work, overrides, args.replicates, args.max_runs, args.workers, shared,
                    log, sets)
    reach_result = reach(work, overrides, args.replicates, 8 if args.quick else MAX_RUNS,
                         args.workers, shared + [work / f"{sets[0][0]}-hidden"], log,
                         results[0]["targets"])
    granites = []
    if args.benchmark or args.quick:
        g_over = ["packing.n_particles=200", "compression.velocity=1.0e-4",
                  "compression.record_every=20"] if args.quick else []
        for title, config in (("The benchmark's pentagons", GRANITE),
                              ("Random convex octagons of elongation 2", GRANITE_CONVEX)):
            name = config.stem + ("-quick" if args.quick else "")
            granites.append((title, config, calibrate(
                config, work / name, list(GRANITE_TARGETS), DEFAULT_FREE, {},
                args.replicates, 12 if args.quick else MAX_RUNS, g_over, args.workers,
                args.samples, log)))
    write(args, lin, results, reach_result, granites, args.out)


if __name__ == "__main__":
    main()
