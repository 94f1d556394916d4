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
    assert result.stderr.splitlines() == ["solver.dt: must be > 0 or auto (got -1)"]
    assert "Traceback" not in result.output
    assert result.stdout == ""
    assert list(tmp_path.iterdir()) == [config]  # nothing written


def test_several_problems_are_one_line_each(tmp_path):
    config = tmp_path / "bad.yaml"
    config.write_text("solver: {dt: -1, foo: 3}\n", encoding="utf-8")
    result = runner.invoke(app, ["pack", str(config), "--set", "contact.mu_pp=-2"])
    assert result.exit_code == 2
    assert result.stderr.splitlines() == [
        "solver.dt: must be > 0 or auto (got -1)",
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


def test_every_option_has_help_and_every_command_names_the_config_reference():
    import typer

    from cdem.plot import KINDS, SWEEP_KINDS

    group = typer.main.get_command(app)
    for name, command in group.commands.items():
        for param in command.params:
            if param.param_type_name == "option":
                assert (param.help or "").strip(), (name, param.name)
        result = runner.invoke(app, [name, "--help"], env={"COLUMNS": "200"})
        assert result.exit_code == 0
        assert "docs/config.md" in result.stdout, name
        assert "<bool>" not in result.stdout and " ." not in result.stdout, result.stdout
    plot_help = runner.invoke(app, ["plot", "--help"], env={"COLUMNS": "200"}).stdout
    for kind in KINDS + SWEEP_KINDS:
        assert kind in plot_help, kind


def test_the_config_reference_is_current():
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[2] / "scripts" / "config_reference.py"
    result = subprocess.run([sys.executable, str(script), "--check"], capture_output=True,
                            text=True)
    assert result.returncode == 0, result.stdout + result.stderr
