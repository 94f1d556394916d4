"""Every config in configs/ runs: loaded as shipped, then packed and compressed for a
few steps at a small size (the physics of the full sizes is in the benchmark reports)."""

from __future__ import annotations

from pathlib import Path

import pytest

from cdem import api
from cdem.spec import load_spec

CONFIGS = sorted((Path(__file__).resolve().parents[2] / "configs").rglob("*.yaml"))
# the polyhedral configs' few steps take 13 s (packing 60 polyhedra): the slow suite's
SLOW_CONFIGS = {"dodecahedra.yaml"}


def test_there_are_configs():
    assert len(CONFIGS) >= 2


@pytest.mark.parametrize(
    "path", [pytest.param(p, marks=pytest.mark.slow) if p.name in SLOW_CONFIGS else p
             for p in CONFIGS], ids=lambda p: p.name)
def test_config_runs_a_few_steps(path, tmp_path):
    spec = load_spec(path)  # as shipped: every key valid
    # 60 grains jam below the paper's 0.84 (walls order the grains): phi 0.8 here (60
    # spheres at 0.5 in 3D, below their jamming fraction; 60 polyhedra at 0.45: in a box
    # 3.4 d wide, dodecahedra jam at 0.50-0.51 on some seeds).
    if spec.dimension == 3:
        phi = 0.5 if spec.packing.shape == "sphere" else 0.45
    else:
        phi = 0.8
    extra = ["packing.final_mix_travel=1"] if spec.dimension == 3 else []   # (6667 steps
    # of shaking at its default 20 d: the time of this test, not what it checks)
    small = load_spec(path, [*extra, "packing.n_particles=60", f"packing.phi={phi}",
                             "compression.max_steps=60",
                             "compression.record_every=20", "compression.snapshot_every=40",
                             "compression.checkpoint_every=40"])
    assert small.name == spec.name
    out = api.compress(small, out=tmp_path / "run", quiet=True)
    files = ("sample.h5", "stress_strain.csv", "summary.json")
    if spec.dimension == 2:  # (3D runs write no snapshots yet: cdem.runs3d)
        files += ("run.h5", "run.xdmf")
    for name in files:
        assert (out / name).is_file(), name


SWEEPS = sorted((Path(__file__).resolve().parents[2] / "configs").rglob("*.yml"))


@pytest.mark.parametrize("path", SWEEPS, ids=lambda p: p.name)
def test_sweep_file_is_valid_and_plans_its_runs(path):
    import math

    import yaml

    from cdem.sweep import load_sweep

    plan = load_sweep(path)  # every grid point checked by the spec models
    raw = yaml.safe_load(path.read_text())
    # The cartesian grid times the replicates (a reference sweep has a single point).
    expected = math.prod(len(v) for v in raw["grid"].values()) * raw.get("replicates", 1)
    assert len(plan.runs) == expected >= 1
    assert len({r.run_id for r in plan.runs}) == len(plan.runs)
