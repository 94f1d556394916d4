"""`cdem pack` input checks and failures: exit status, message, nothing written."""

from __future__ import annotations

import math

import h5py
import pytest
from typer.testing import CliRunner

from cdem.cli import app
from cdem.io.sample import SampleFileError, read_sample

runner = CliRunner()
# The share of its disc that a regular pentagon fills (the disc basis of phi).
PENTAGON = 5 * math.sin(2 * math.pi / 5) / (2 * math.pi)

BASE = """name: t
seed: 3
packing: {n_particles: 60, phi: 0.7}
cohesion: {z: 6.0}
"""


@pytest.mark.parametrize(("override", "line"), [
    ("packing.phi=0", "packing.phi: must be > 0 (got 0)"),
    ("packing.phi=1", "packing.phi: must be < 1 (got 1)"),
    ("packing.n_particles=1", "packing.n_particles: must be >= 2 (got 1)"),
    ("packing.aspect_ratio=0", "packing.aspect_ratio: must be > 0 (got 0)"),
    ("packing.size_range=[1.5, 0.5]",
     "packing.size_range: must be two increasing finite sizes > 0 (got [1.5, 0.5])"),
])
def test_bad_packing_values_exit_2_naming_key_and_value(tmp_path, override, line):
    config = tmp_path / "c.yaml"
    config.write_text(BASE, encoding="utf-8")
    result = runner.invoke(app, ["pack", str(config), "-o", str(tmp_path / "out"),
                                 "--set", override, "--quiet"])
    assert result.exit_code == 2, result.output
    assert result.stderr.splitlines() == [line]
    assert list(tmp_path.iterdir()) == [config]


def test_unknown_shape_exits_2(tmp_path):
    config = tmp_path / "c.yaml"
    config.write_text(BASE, encoding="utf-8")
    result = runner.invoke(app, ["pack", str(config), "-o", str(tmp_path / "out"),
                                 "--set", "packing.shape=heptagon", "--quiet"])
    assert result.exit_code == 2
    [line] = result.stderr.splitlines()
    assert line.startswith("packing.shape: ") and "heptagon" in line
    assert list(tmp_path.iterdir()) == [config]


def test_unwritable_output_exits_2(tmp_path):
    config = tmp_path / "c.yaml"
    config.write_text(BASE, encoding="utf-8")
    blocker = tmp_path / "file"
    blocker.write_text("x")
    result = runner.invoke(app, ["pack", str(config), "-o", str(blocker), "--quiet"])
    assert result.exit_code == 2
    assert result.stderr.strip() == f"out: not a directory (got {str(blocker)!r})"


def test_unreachable_phi_stops_with_the_phi_reached_and_writes_nothing(tmp_path):
    # Frictionless pentagons under this protocol jam near 0.83-0.85 of their own area:
    # 0.89 cannot be reached (above 0.90 the spec refuses the target at once, exit 2).
    config = tmp_path / "c.yaml"
    config.write_text(BASE, encoding="utf-8")
    out = tmp_path / "out"
    result = runner.invoke(app, ["pack", str(config), "-o", str(out), "--set",
                                 "packing.phi=0.89", "--set", "packing.phi_basis=grain",
                                 "--quiet"])
    assert result.exit_code == 1
    assert "compression stalled at phi = 0.8" in result.stderr
    assert "(no sample written)" in result.stderr
    assert not out.exists()


def test_pack_writes_a_sample_with_the_contract_attributes(tmp_path):
    config = tmp_path / "c.yaml"
    config.write_text(BASE, encoding="utf-8")
    out = tmp_path / "out"
    result = runner.invoke(app, ["pack", str(config), "-o", str(out)])  # not quiet: the line
    assert result.exit_code == 0, result.output
    with h5py.File(out / "sample.h5", "r") as f:
        for key in ("phi", "phi_grain", "phi_disc", "phi_basis", "aspect_ratio", "z",
                    "z_bulk", "n_particles", "n_pairs", "seed", "cdem_version"):
            assert key in f.attrs, key
        assert f.attrs["seed"] == 3 and f.attrs["n_particles"] == 60
        # phi keeps its meaning (the grains' fraction); the target 0.7 is on the disc basis
        assert f.attrs["phi"] == f.attrs["phi_grain"] and f.attrs["phi_basis"] == "disc"
        assert f.attrs["phi_disc"] == pytest.approx(f.attrs["phi_grain"] / PENTAGON, rel=1e-12)
        assert f.attrs["phi_disc"] == pytest.approx(0.7, abs=0.005)
        label = f"phi {f.attrs['phi_disc']:.4f} (disc; grain {f.attrs['phi_grain']:.4f}),"
        spec_yaml = f["parameters/spec_yaml"][()].decode()
    [line] = [k for k in result.stderr.splitlines() if k.startswith("sample: ")]
    assert label in line, line
    assert "n_particles: 60" in spec_yaml
    sample = read_sample(out / "sample.h5")
    assert sample.n_particles == 60 and len(sample.pairs) == sample.attrs["n_pairs"]
    # no temporary left (.lock: the directory lock, cdem.io.lock)
    assert sorted(p.name for p in out.iterdir()) == [".lock", "sample.h5"]


def test_foreign_files_are_refused(tmp_path):
    with pytest.raises(SampleFileError, match="no such file"):
        read_sample(tmp_path / "absent.h5")
    text = tmp_path / "text.h5"
    text.write_text("not hdf5")
    with pytest.raises(SampleFileError, match="not an HDF5 file"):
        read_sample(text)
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = 1
    with pytest.raises(SampleFileError, match="not a cdem sample"):
        read_sample(other)
