"""scripts/paper_reproduction.py: the verdicts on constructed numbers, ``--collect`` on a
tiny real sweep (one 40-grain run past its peak, run in-process as ``cdem sweep`` runs
it), and the report built from synthetic tables made of that run."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]


def _script():
    path = ROOT / "scripts" / "paper_reproduction.py"
    spec = importlib.util.spec_from_file_location("paper_reproduction", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["paper_reproduction"] = module
    spec.loader.exec_module(module)
    return module


pr = _script()


# -- verdicts on constructed numbers ------------------------------------------------------------

def rotation_rows(e: dict[float, float], seeds=(0, 1, 2), law="paper") -> pd.DataFrame:
    """Runs of one law whose E_M at each R/r is ``e[R/r]`` times a packing's own scale."""
    rows = [{"run_id": f"{law}{s}{r}", "seed": s, "cohesion.R_over_r": r,
             "cohesion.displacement": law, "E_M": (1.0 + 0.05 * s) * v}
            for s in seeds for r, v in e.items()]
    return pd.DataFrame(rows)


def test_rotation_gain_of_1_2_with_80_percent_below_one_holds():
    ratio, below = pr.rotation_checks(rotation_rows({0.0: 1.0, 1.0: 1.16, 2.0: 1.2}), "paper")
    assert ratio.ok is True and "1.200" in ratio.measured
    assert below.ok is True and "80%" in below.measured


def test_rotation_gain_of_1_05_misses_and_a_late_gain_misses():
    ratio, _ = pr.rotation_checks(rotation_rows({0.0: 1.0, 1.0: 1.04, 2.0: 1.05}), "paper")
    assert ratio.ok is False
    _, below = pr.rotation_checks(rotation_rows({0.0: 1.0, 1.0: 1.1, 2.0: 1.2}), "paper")
    assert below.ok is False  # half the gain below R/r = 1, not 2/3
    pending = pr.rotation_checks(rotation_rows({1.0: 1.0, 2.0: 1.2}), "paper")
    assert [v.ok for v in pending] == [None, None]  # no R/r = 0


def test_a_direction_claim_needs_its_difference_beyond_the_spread():
    def levels(means, noise):
        return [(lv, pd.Series([m - noise, m, m + noise], index=[0, 1, 2]))
                for lv, m in zip((0.6, 0.7, 0.84), means, strict=True)]

    assert pr.trend(levels((1.0, 1.1, 1.2), 0.01), +1)[0] is True
    assert pr.trend(levels((1.0, 1.01, 1.02), 0.1), +1)[0] == pr.UNRESOLVED
    assert pr.trend(levels((1.2, 1.1, 1.0), 0.01), +1)[0] is False
    assert pr.trend(levels((1.2, 1.1, 1.0), 0.01), -1)[0] is True
    # paired by packing: a shift common to the packings is no spread
    a = pd.Series([1.0, 2.0, 3.0], index=[0, 1, 2])
    assert pr.difference(a, a + 0.01, paired=True) == pytest.approx((0.01, 0.0))
    assert pr.difference(a, a + 0.01, paired=False)[1] == pytest.approx(np.sqrt(2.0))


def friction_rows(e_gain: float, nu=lambda phi, mu: 0.18 - 0.01 * mu + 0.05 * phi):
    rows = []
    for phi in (0.6, 0.7, 0.84):
        for mu in (0.0, 0.3, 0.7):
            for s in (0, 1, 2):
                rows.append({"run_id": f"f{phi}{mu}{s}", "seed": s, "packing.phi": phi,
                             "contact.mu_pp": mu, "E_M": (1 + 0.01 * s) * (1 + e_gain * phi * mu),
                             "nu_M": nu(phi, mu) + 1e-4 * s,
                             "touching_start": 0.01 + 0.02 * phi + 1e-4 * s,
                             "drop_after_peak": 0.95, "secondary_peaks": 3,
                             "secondary_amplitude": 0.2, "stop_reason": "eps_max"})
    return pd.DataFrame(rows)


def test_friction_verdicts_on_constructed_runs():
    v = {x.criterion.split(" (")[0]: x.ok for x in pr.friction_checks(friction_rows(0.02))}
    assert v["E_M / E_M(mu 0) within 4% at every phi"] is True  # at most 1.2 %
    assert v["the friction effect larger at higher phi"] is True
    assert v["nu_M higher at higher phi"] is True
    assert v["nu_M higher at smaller mu"] is True
    assert v["nu_M saturating above mu 0.3"] is False  # linear in mu: no saturation
    assert v["the touching share"] is True
    v = {x.criterion.split(" (")[0]: x.ok for x in pr.friction_checks(friction_rows(0.2))}
    assert v["E_M / E_M(mu 0) within 4% at every phi"] is False  # 11.8 % at 0.84
    saturating = friction_rows(0.02, nu=lambda phi, mu: 0.18 - 0.01 * min(mu, 0.3))
    v = {x.criterion.split(" (")[0]: x.ok for x in pr.friction_checks(saturating)}
    assert v["nu_M saturating above mu 0.3"] is True


def test_benchmark_fifths_and_sequence():
    assert pr.fifths_ratio(0.2, 0.15) == pytest.approx(4 / 3)
    assert pr.fifths_ratio(0.2, 0.0) == np.inf
    from cdem.analysis.behaviour import (
        breakage_events,
        breakage_sequence,
        event_clustering,
        fifths,
    )

    box = (0.0, 0.0, 100.0, 120.0)
    rng = np.random.default_rng(0)
    # early: 30 events spread at random, each a pair of breakages 0.5 apart (one pair's
    # two interactions); late: the same count of breakages as 5 events along one crack
    centres = []
    while len(centres) < 30:  # at random, none within 3 of another (so 30 events)
        c = rng.uniform((5, 5), (95, 115))
        if all(np.hypot(*(c - o)) > 3.0 for o in centres):
            centres.append(c)
    centres = np.array(centres)
    early = np.repeat(centres, 2, axis=0) + np.tile([[0.0, 0.0], [0.5, 0.0]], (30, 1))
    crack = np.column_stack((np.repeat(np.arange(5) * 18.0, 12) + np.tile(np.arange(12) * 0.4, 5),
                             np.full(60, 60.0)))
    labels = breakage_events(crack, link=1.5)
    assert labels.max() + 1 == 5 and (labels[:12] == 0).all()
    xy = np.vstack((early, crack))
    steps = np.arange(len(xy))
    seq = breakage_sequence(xy, steps, peak_step=len(xy) - 1, box=box, link=1.5, parts=2)
    assert seq["n_third"] == 60 and seq["stage1_step"] == 59
    # the events, not the breakages: 30 events early, 5 late
    assert (seq["events_early"], seq["events_late"]) == (30, 5)
    # random centres: clustering within the spread of 30 random points' mean nearest
    # distance (its relative standard deviation is about 0.1 at 30 points)
    assert 0.75 < seq["clustering_early"] < 1.3
    # five events 18 apart on a line, against five random points' mean nearest distance
    # (about 0.5 sqrt(area / 5) = 24.5 less edge effects): gathered, above 1
    assert seq["clustering_late"] > 1.0
    # two events at the same place: infinitely gathered; one event: nan
    assert event_clustering(np.array([[1.0, 1.0], [1.0, 1.0]]), box) == np.inf
    assert np.isnan(event_clustering(np.array([[1.0, 1.0]]), box))
    top, bottom = fifths(np.array([[1, 119], [1, 1], [1, 2], [1, 60]]), box)
    assert (top, bottom) == (0.25, 0.5)


def test_curve_measures_up_to_90_percent_and_after_the_peak():
    from cdem.analysis.behaviour import mismatch_up_to, residual_stiffness

    strain = np.linspace(0, 0.02, 201)
    stress = np.where(strain <= 0.01, strain, 0.0)  # peak 0.01 at row 100
    stress[100:121] = np.linspace(0.01, 0.001, 21)  # the drop to 10 % of the peak
    stress[120:] = 0.001 + 0.5 * (strain[120:] - strain[120])  # the broken sample reloads
    mismatch = np.where(strain < 0.0085, 0.001 * stress, 0.0)
    mismatch[95] = 0.005  # above 90 % of the peak: not counted
    t = pd.DataFrame({"step": np.arange(201) * 10, "strain": strain, "stress_top": stress,
                      "stress_mismatch_mean": mismatch})
    m = mismatch_up_to(t)
    assert m["mismatch"] == pytest.approx(0.001 * strain[84] / 0.01)
    r = residual_stiffness(t)
    assert r["stiffness"] == pytest.approx(0.5) and r["rows"] == 81
    flat = t.assign(stress_top=np.where(np.arange(201) <= 100, stress, 0.0))
    assert residual_stiffness(flat)["stiffness"] == pytest.approx(0.0, abs=1e-12)
    falling = t.assign(stress_top=np.where(np.arange(201) <= 100, stress,
                                           0.01 - 1e-5 * np.arange(201)))
    assert np.isnan(residual_stiffness(falling)["stiffness"])  # still falling at the stop


def test_strength_coordination_and_phi_verdicts():
    sig = np.array([2e-4, 1e-3, 5e-3])
    df = pd.DataFrame({"run_id": ["a", "b", "c"], "seed": 1, "cohesion.sigma_r": sig,
                       "E_M": [1.0, 1.01, 1.02], "peak_stress": 0.9 * sig,
                       "peak_strain": 0.85 * sig, "secondary_peaks": [0, 3, 5],
                       "secondary_amplitude": [0.0, 0.2, 0.3], "stop_reason": "eps_max",
                       "start_jump": 0.01, "transits_to_peak": 200.0,
                       "touching_half_peak": 0.02})
    assert [v.ok for v in pr.strength_checks(df, "strength")[:4]] == [True, True, True, True]
    df.loc[0, "E_M"] = 0.9
    assert pr.strength_checks(df, "strength")[0].ok is False
    z = pd.DataFrame({"run_id": list("abcd"), "seed": 1, "cohesion.z": [3.0, 4.0, 5.0, 6.0],
                      "E_M": [0.3, 0.6, 0.9, 1.2], "peak_stress": [1, 2, 3, 4],
                      "secondary_amplitude": [0.1, 0.2, 0.3, 0.4],
                      "residual_stiffness": [0.01, 0.02, 0.01, 0.05],
                      "localisation_stop": [0.2, 0.3, 0.4, 0.5]})
    assert [v.ok for v in pr.coordination_checks(z)] == [True, True, True, False, True]
    phi = pd.DataFrame({"run_id": list("ab"), "seed": 1, "packing.phi": [0.6, 0.84],
                        "E_M": [1.0, 1.3], "z": 5.4, "z_bulk": [6.01, 5.9]})
    assert [v.ok for v in pr.phi_checks(phi)] == [True, True, False]


def test_the_grid_keys_of_a_results_table_with_or_without_the_seed_in_the_grid():
    grid_seed = pd.DataFrame(columns=["run_id", "status", "seed", "cohesion.R_over_r",
                                      "peak_stress", "timing_s.steps"])
    assert pr._grid_keys(grid_seed) == ["cohesion.R_over_r"]
    plain = pd.DataFrame(columns=["run_id", "status", "packing.phi", "seed", "E_M"])
    assert pr._grid_keys(plain) == ["packing.phi"]


# -- --collect on a tiny real sweep, the report from synthetic tables ------------------------------

BASE = {"name": "t", "seed": 1, "packing": {"n_particles": 40, "phi": 0.75},
        "cohesion": {"displacement": "paper"},
        "compression": {"velocity": 2.5e-4, "eps_max": 0.012, "stop_fraction": 0.0,
                        "max_steps": 2200, "record_every": 20, "snapshot_every": 200,
                        "checkpoint_every": 1000}}


@pytest.fixture(scope="module")
def collected(tmp_path_factory):
    """A one-run benchmark-seeds sweep (the sweep's own tasks, without Dask), collected."""
    from cdem.sweep import Results, load_sweep, pack_task, result_row, run_task

    root = tmp_path_factory.mktemp("paper")
    configs = root / "configs"
    configs.mkdir()
    (configs / "benchmark-seeds.yml").write_text(yaml.safe_dump(
        {"name": "b", "base": BASE, "grid": {"seed": [1]}}), encoding="utf-8")
    sweep = load_sweep(configs / "benchmark-seeds.yml")
    out = root / "runs" / "paper" / "benchmark-seeds"
    results = Results(out / "results.csv")
    for run in sweep.runs:
        packed = pack_task(run.spec, str(out / "samples" / run.packing_id / "sample.h5"))
        results.append(result_row(run, sweep.keys, run_task(
            run.spec, str(out / "runs" / run.run_id), packed)))
    data = root / "data"
    found = pr.collect(root / "runs", data, "abc1234", configs, say=lambda _: None)
    return root, data, found, out / "runs" / sweep.runs[0].run_id


def test_collect_writes_the_tables(collected):
    _, data, found, run_dir = collected
    assert found == {"benchmark-seeds": 1}
    t = pr.read_csv(data / "benchmark-seeds.csv")
    r = t.iloc[0]
    assert r.status == "ok" and r.seed == 1 and r.runs_commit == "abc1234"
    for col in ("run_id", "E_M", "nu_M", "peak_step", "timing_s.steps", "packing_id",
                *pr.SPEC_KEYS, *pr.RUN_COLUMNS):
        assert col in t.columns, col
    assert r["cohesion.displacement"] == "paper" and r["cohesion.n_pts"] == 2
    assert 0 < r.touching_start < 1 and r.n_breakages > 0
    curve = pd.read_csv(run_dir / "stress_strain.csv")
    curves = pr.read_csv(data / "curves.csv.gz")
    assert list(curves.columns) == ["run_id", *pr.CURVE_COLUMNS] and len(curves) == len(curve)
    assert np.allclose(curves.stress_top, curve.stress_top, rtol=1e-5, atol=1e-12)
    breaks = pr.read_csv(data / "breakages.csv.gz")
    assert list(breaks.columns) == ["run_id", *pr.BREAKAGE_COLUMNS]
    assert len(breaks) == r.n_breakages
    samples = pr.read_csv(data / "samples.csv")
    assert len(samples) == 1 and samples.packing_id[0] == r.packing_id
    assert {"phi_grain", "phi_disc", "z_bulk", "bottom_per_d", "fabric_bonds",
            "pack_wall_time_s"} <= set(samples.columns)
    studies = pr.read_csv(data / "studies.csv").set_index("study")
    assert studies.loc["benchmark-seeds", "planned"] == 1
    assert not (data / "rotation.csv").exists()  # no sweep directory: no table


def synthetic(data: Path, out: Path) -> None:
    """Tables for every study made of the collected run: its row and curve under new
    run ids, the keys and E_M set per study."""
    row = pr.read_csv(data / "benchmark-seeds.csv").iloc[0]
    curve = pr.read_csv(data / "curves.csv.gz")
    breaks = pr.read_csv(data / "breakages.csv.gz")
    grids = {
        "benchmark-seeds": [{"seed": s} for s in (0, 1, 2)],
        "rotation": [{"seed": s, "cohesion.displacement": law, "cohesion.R_over_r": r,
                      "E_M": row.E_M * (1 + g * r / (r + 0.3))}
                     for s in (0, 1, 2) for law, g in (("paper", 0.15), ("objective", 0.02))
                     for r in (0.0, 0.5, 1.0, 1.5, 2.0)],
        "friction": [{"seed": s, "packing.phi": p, "contact.mu_pp": m,
                      "E_M": row.E_M * (1 + 0.02 * m * p), "nu_M": 0.15 + 0.04 * p - 0.01 * m}
                     for s in (0, 1, 2) for p in (0.6, 0.7, 0.84) for m in (0.0, 0.3, 0.7)],
        "phi": [{"packing.phi": p, "E_M": row.E_M * (0.7 + p / 2)} for p in (0.6, 0.7, 0.84)],
        "coordination": [{"cohesion.z": z, "E_M": row.E_M * z / 6} for z in (3.0, 4.0, 6.0)],
        "strength": [{"cohesion.sigma_r": v, "peak_stress": row.peak_stress * v / 5e-3}
                     for v in (2e-4, 1e-3, 5e-3)],
        "strength-qs": [{"cohesion.sigma_r": v, "compression.velocity": 2e-5 * v / 5e-3}
                        for v in (2e-4, 5e-3)],
    }
    curves, brks, manifest = [], [], []
    for study, points in grids.items():
        rows = []
        for k, p in enumerate(points):
            rid = f"{study}-{k:03d}"
            rows.append({**row.to_dict(), **p, "run_id": rid})
            curves.append(curve.assign(run_id=rid))
            brks.append(breaks.assign(run_id=rid))
        pr.write_csv(pd.DataFrame(rows), out / f"{study}.csv")
        manifest.append({"study": study, "planned": len(points) + (study == "strength") * 2,
                         "ok": len(points), "failed": 0, "runs_commit": "abc1234"})
    pr.write_csv(pd.concat(curves), out / "curves.csv.gz", pr.FLOAT_FORMAT)
    pr.write_csv(pd.concat(brks), out / "breakages.csv.gz", pr.FLOAT_FORMAT)
    pr.write_csv(pd.DataFrame(manifest), out / "studies.csv")
    (out / "samples.csv").write_bytes((data / "samples.csv").read_bytes())


def test_the_report_builds_from_the_tables(collected, tmp_path, monkeypatch):
    root, data, _, _ = collected
    tables = tmp_path / "data"
    synthetic(data, tables)
    (tables / "phi.csv").unlink()  # a study not collected yet: its section says so
    report = tmp_path / "docs" / "paper-reproduction.md"
    lin = pd.DataFrame([{"sample": "s", "gap_max": g, "law": "paper", "contacts": c,
                         "R_over_r": r, "E_M": 1 + (c != "none") * g * r, "contact_share": g,
                         "phi_basis": "disc"} for g in (0.0, 0.01, 0.05) for c in
                        ("none", "frictionless") for r in (0.0, 1.0, 2.0)])
    data_ = pr.load(tables)
    data_.linear = lin
    stale = report.parent / "figures" / "paper" / "old.png"
    stale.parent.mkdir(parents=True)
    stale.write_bytes(b"")
    monkeypatch.setattr(pr, "DPI", 40)  # the figures are drawn whole, written small
    pr.build(data_, report, tables)
    text = report.read_text()
    for heading in ("## The benchmark", "## The samples", "## Rotation", "## Friction",
                    "## Solid fraction", "## Coordination", "## Strength", "## The data"):
        assert heading in text
    assert "The runs came from commit abc1234" in text
    assert "`strength.csv`: pending: 3 of 5 runs." in text
    assert "No run of `phi.csv` in the tables." in text
    assert "cohesion.displacement `objective, paper`" in text  # the rotation's reading
    assert "### The mechanism" in text and "**holds**" in text
    assert "| paper: E_M(R/r 2) / E_M(R/r 0) within 1.10-1.30 |" in text
    figures = sorted(p.name for p in (report.parent / "figures" / "paper").glob("*.png"))
    assert "benchmark-fig3.png" in figures and "old.png" not in figures
    for name in figures:
        assert f"figures/paper/{name}" in text


@pytest.mark.parametrize("name", ["runs.csv", "runs.csv.gz"])
def test_commit_columns_keep_a_hash_of_digits_and_an_e_as_text(tmp_path, name):
    """``93e9191`` reads as the float inf unless its column is kept as text (the reports
    name the runs' commit from these tables); the header is read plain or gzipped."""
    path = tmp_path / name
    pd.DataFrame({"seed": [0], "runs_commit": ["93e9191"],
                  "collected_at_commit": ["1234567"]}).to_csv(path, index=False)
    assert pd.read_csv(path).runs_commit.iloc[0] == float("inf")   # the trap
    back = pr.read_csv(path)
    assert back.runs_commit.iloc[0] == "93e9191"
    assert back.collected_at_commit.iloc[0] == "1234567"
