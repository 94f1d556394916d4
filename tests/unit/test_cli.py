"""The `cdem` command line: version, exit status and error reporting (cdem.cli)."""

from __future__ import annotations

from typer.testing import CliRunner

from cdem import __version__
from cdem.cli import app

runner = CliRunner()


def test_version_prints_package_version():
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.stdout.strip() == f"cdem {__version__}"


def test_bad_value_exits_2_with_one_line_and_no_traceback(tmp_path):
    config = tmp_path / "bad.yaml"
    config.write_text("solver: {dt: -1}\n", encoding="utf-8")
    result = runner.invoke(app, ["compress", str(config)])
    assert result.exit_code == 2
    assert result.stderr.splitlines() == ["solver.dt: must be > 0 (got -1)"]
    assert "Traceback" not in result.output
    assert result.stdout == ""
    assert list(tmp_path.iterdir()) == [config]  # nothing written


def test_several_problems_are_one_line_each(tmp_path):
    config = tmp_path / "bad.yaml"
    config.write_text("solver: {dt: -1, foo: 3}\n", encoding="utf-8")
    result = runner.invoke(app, ["pack", str(config), "--set", "contact.mu_pp=-2"])
    assert result.exit_code == 2
    assert result.stderr.splitlines() == [
        "solver.dt: must be > 0 (got -1)",
        "solver.foo: unknown key (got 3)",
        "contact.mu_pp: must be >= 0 (got -2)",
    ]


def test_missing_config_exits_2(tmp_path):
    missing = tmp_path / "absent.yaml"
    result = runner.invoke(app, ["compress", str(missing)])
    assert result.exit_code == 2
    assert result.stderr.strip() == f"{missing}: file not found"
    assert "Traceback" not in result.output


def test_malformed_set_exits_2(tmp_path):
    config = tmp_path / "ok.yaml"
    config.write_text("name: ok\n", encoding="utf-8")
    result = runner.invoke(app, ["compress", str(config), "--set", "solver.dt"])
    assert result.exit_code == 2
    assert result.stderr.strip() == "--set solver.dt: expected key=value (got 'solver.dt')"


def test_pack_without_a_packing_section_exits_2(tmp_path):
    config = tmp_path / "ok.yaml"
    config.write_text("name: ok\n", encoding="utf-8")
    result = runner.invoke(app, ["pack", str(config), "-o", str(tmp_path / "out"), "--quiet"])
    assert result.exit_code == 2
    assert result.stderr.strip() == (
        "packing: the section is required to pack a sample (got none)")
    assert list(tmp_path.iterdir()) == [config]


def test_compress_without_a_compression_section_exits_2(tmp_path):
    config = tmp_path / "ok.yaml"
    config.write_text("name: ok\n", encoding="utf-8")
    result = runner.invoke(app, ["compress", str(config), "-o", str(tmp_path / "o"), "--quiet"])
    assert result.exit_code == 2
    assert result.stderr.strip() == "compression: the section is required to compress (got none)"
    assert list(tmp_path.iterdir()) == [config]


def test_sweep_with_missing_file_exits_2(tmp_path):
    result = runner.invoke(app, ["sweep", str(tmp_path / "grid.yaml")])
    assert result.exit_code == 2
    assert result.stderr.strip().endswith("grid.yaml: file not found")


def test_plot_with_missing_input_exits_2(tmp_path):
    result = runner.invoke(app, ["plot", str(tmp_path / "runs" / "demo")])
    assert result.exit_code == 2
    assert result.stderr.strip().endswith("demo: not found")
