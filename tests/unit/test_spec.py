"""Loading, overriding and validating experiment specs (cdem.spec)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

from cdem.spec import (
    CohesionSpec,
    ContactSpec,
    ExperimentSpec,
    SolverSpec,
    SpecError,
    config_hash,
    load_spec,
    resolved_yaml,
)

# A complete experiment spec, every section with the keys users and checks rely on (README,
# docs/config.md), written as a user writes it: a change here is a change of that layout.
FULL_EXAMPLE = """\
name: demo
seed: 1
packing:     {n_particles: 500, shape: pentagon, size_range: [0.5, 1.5],
              orientation: same, phi: 0.84, aspect_ratio: 1.2}
cohesion:    {E: 1.0, nu: 0.25, sigma_r: 5.0e-3, R_over_r: 1.0, z: 6.0,
              section: voronoi, damping_ratio: 1.0}
contact:     {mu_pp: 0.3, mu_pw: 0.5}
solver:      {dt: 0.1, theta: 0.5, tol: 1.666e-4, max_iter: 200}
compression: {velocity: 2.0e-5, eps_max: 0.01, stop_fraction: 0.3,
              record_every: 100, snapshot_every: 5000, checkpoint_every: 20000,
              max_steps: 1000000}
"""

LINE_FORMAT = re.compile(r"^[\w.\-\[\]]+: .+ \(got .+\)$")


def write(tmp_path: Path, text: str, name: str = "spec.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def problems(**kwargs) -> list[str]:
    with pytest.raises(SpecError) as caught:
        load_spec(**kwargs)
    return caught.value.lines


def test_defaults_without_any_input():
    spec = load_spec()
    assert spec.name == "run"
    assert spec.seed == 1
    assert spec.solver == SolverSpec()
    assert spec.solver.dt == 0.1
    assert spec.solver.theta == 0.5
    assert spec.solver.tol == 1.666e-4
    assert spec.solver.max_iter == 200
    assert spec.solver.alert_distance == 0.05
    assert spec.solver.recovery_speed == 0.0
    assert spec.solver.recovery_rate == 0.2
    assert spec.solver.steps_per_chunk == 1000
    assert spec.solver.seed == 0
    assert spec.contact == ContactSpec(mu_pp=0.3, mu_pw=0.5, e_pp=0.0, e_pw=0.0)
    assert spec.packing is None and spec.cohesion is None and spec.compression is None


def test_empty_file_gives_defaults(tmp_path):
    assert load_spec(write(tmp_path, "")) == ExperimentSpec()


def test_empty_section_gives_defaults(tmp_path):
    spec = load_spec(write(tmp_path, "solver:\n  # dt: 0.2\n"))
    assert spec.solver == SolverSpec()


def test_interface_example_loads(tmp_path):
    spec = load_spec(write(tmp_path, FULL_EXAMPLE))
    assert spec.name == "demo"
    assert spec.solver.tol == pytest.approx(1.666e-4)
    assert spec.contact.mu_pw == 0.5
    assert spec.packing.n_particles == 500
    assert spec.packing.size_range == [0.5, 1.5]
    assert spec.cohesion.sigma_r == pytest.approx(5.0e-3)
    assert spec.cohesion.z == 6.0 and spec.cohesion.section == "voronoi"
    assert spec.compression.max_steps == 1_000_000


def test_data_mapping_is_validated_and_not_modified():
    data = {"solver": {"dt": 0.01}}
    spec = load_spec(data=data, overrides=["solver.theta=1"])
    assert spec.solver.dt == 0.01 and spec.solver.theta == 1.0
    assert data == {"solver": {"dt": 0.01}}


@pytest.mark.parametrize(
    "section, key, value, line",
    [
        ("solver", "dt", 0, "solver.dt: must be > 0 or auto (got 0)"),
        ("solver", "dt", -1, "solver.dt: must be > 0 or auto (got -1)"),
        ("solver", "theta", 0.4, "solver.theta: must be >= 0.5 (got 0.4)"),
        ("solver", "theta", 1.5, "solver.theta: must be <= 1 (got 1.5)"),
        ("solver", "tol", 0.0, "solver.tol: must be > 0 (got 0.0)"),
        ("solver", "max_iter", 0, "solver.max_iter: must be >= 1 (got 0)"),
        ("solver", "alert_distance", -0.1, "solver.alert_distance: must be >= 0 (got -0.1)"),
        ("solver", "recovery_speed", -1, "solver.recovery_speed: must be >= 0 (got -1)"),
        ("solver", "recovery_rate", 1.2, "solver.recovery_rate: must be <= 1 (got 1.2)"),
        ("solver", "steps_per_chunk", 0, "solver.steps_per_chunk: must be >= 1 (got 0)"),
        ("solver", "seed", -3, "solver.seed: must be >= 0 (got -3)"),
        ("contact", "mu_pp", -0.1, "contact.mu_pp: must be >= 0 (got -0.1)"),
        ("contact", "mu_pw", -1, "contact.mu_pw: must be >= 0 (got -1)"),
        ("contact", "e_pp", 1.1, "contact.e_pp: must be <= 1 (got 1.1)"),
        ("contact", "e_pw", -0.5, "contact.e_pw: must be >= 0 (got -0.5)"),
    ],
)
def test_each_bound_is_refused_with_one_line(tmp_path, section, key, value, line):
    path = write(tmp_path, yaml.safe_dump({section: {key: value}}))
    assert problems(path=path) == [line]


def test_bounds_themselves_are_accepted():
    spec = load_spec(
        data={
            "solver": {"theta": 1, "max_iter": 1, "recovery_rate": 0},
            "contact": {"mu_pp": 0, "e_pp": 1},
        }
    )
    assert spec.solver.theta == 1.0 and spec.solver.max_iter == 1
    assert spec.contact.e_pp == 1.0


def test_wrong_types_are_refused():
    lines = problems(data={"solver": {"dt": "fast", "max_iter": 2.5}, "seed": True})
    assert lines == [
        "seed: must be an integer (got true)",
        "solver.dt: must be a number or auto (got 'fast')",
        "solver.max_iter: must be an integer (got 2.5)",
    ]


def test_non_finite_number_is_refused():
    lines = problems(overrides=["solver.dt=.inf"])
    assert lines == ["solver.dt: must be a finite number or auto (got inf)"]


def test_section_that_is_not_a_mapping_is_refused():
    assert problems(data={"solver": 3}) == ["solver: must be a mapping (got 3)"]


def test_unknown_key_in_a_section(tmp_path):
    path = write(tmp_path, "solver:\n  dt: 0.1\n  foo: 3\n")
    assert problems(path=path) == ["solver.foo: unknown key (got 3)"]


def test_unknown_key_at_top_level(tmp_path):
    path = write(tmp_path, "name: x\nsolvr: {dt: 0.1}\n")
    assert problems(path=path) == ["solvr: unknown key (got {'dt': 0.1})"]


@pytest.mark.parametrize("name", ["", "a/b", "..", ".hidden", "two words", "x\\y"])
def test_name_must_be_safe_as_directory(name):
    lines = problems(data={"name": name})
    assert len(lines) == 1 and lines[0].startswith("name: must be a directory name")
    assert lines[0].endswith(f"(got {name!r})")


def test_several_errors_at_once_one_line_each(tmp_path):
    path = write(tmp_path, "solver: {dt: -1, theta: 2, bogus: 1}\ncontact: {mu_pp: -1}\n")
    lines = problems(path=path, overrides=["nokey"])
    assert lines == [
        "--set nokey: expected key=value (got 'nokey')",
        "solver.dt: must be > 0 or auto (got -1)",
        "solver.theta: must be <= 1 (got 2)",
        "solver.bogus: unknown key (got 1)",
        "contact.mu_pp: must be >= 0 (got -1)",
    ]
    assert all("\n" not in line for line in lines)


def test_error_lines_follow_the_contract_format(tmp_path):
    path = write(tmp_path, "solver: {dt: -1, foo: 3}\ncontact: {e_pw: 7}\nnope: []\n")
    lines = problems(path=path)
    assert len(lines) == 4
    for line in lines:
        assert LINE_FORMAT.match(line), line


def test_spec_error_is_a_value_error_joining_its_lines():
    with pytest.raises(ValueError) as caught:
        load_spec(data={"solver": {"dt": -1, "tol": 0}})
    error = caught.value
    assert isinstance(error, SpecError)
    assert str(error) == "\n".join(error.lines)
    assert len(error.lines) == 2


def test_overrides_of_numbers_bools_lists_and_nested_keys(tmp_path):
    path = write(tmp_path, FULL_EXAMPLE)
    spec = load_spec(
        path,
        [
            "solver.dt=0.05",
            "solver.max_iter=500",
            "solver.tol=1e-6",  # no dot: YAML 1.1 would read a string
            "contact.mu_pp=0",
            "packing.size_range=[0.8, 1.2]",
            "compression.snapshot_every=100",
            "name=dense-1",
        ],
    )
    assert spec.solver.dt == 0.05
    assert spec.solver.max_iter == 500
    assert spec.solver.tol == 1e-6
    assert spec.contact.mu_pp == 0.0
    assert spec.packing.size_range == [0.8, 1.2]
    assert spec.compression.snapshot_every == 100
    assert spec.compression.velocity == pytest.approx(2.0e-5)  # siblings kept
    assert spec.name == "dense-1"
    # An override into an absent section creates the intermediate mapping.
    assert load_spec(data={}, overrides=["cohesion.E=2"]).cohesion.E == 2.0


def test_override_creates_missing_sections():
    spec = load_spec(overrides=["cohesion.E=2.0", "solver.theta=0.75"])
    assert spec.cohesion == CohesionSpec(E=2.0)
    assert spec.solver.theta == 0.75


def test_later_override_wins():
    assert load_spec(overrides=["solver.dt=0.2", "solver.dt=0.3"]).solver.dt == 0.3


def test_override_with_a_bad_value_reports_the_key():
    assert problems(overrides=["solver.dt=-1"]) == ["solver.dt: must be > 0 or auto (got -1)"]
    assert problems(overrides=["solver.typo=1"]) == ["solver.typo: unknown key (got 1)"]


@pytest.mark.parametrize(
    "override, line",
    [
        ("foo", "--set foo: expected key=value (got 'foo')"),
        ("=3", "--set =3: expected key=value (got '=3')"),
        ("solver..dt=3", "--set solver..dt: expected key=value (got 'solver..dt=3')"),
        ("seed.x=3", "--set seed.x: seed is not a mapping (got 1)"),
    ],
)
def test_malformed_override(override, line):
    data = {"seed": 1}
    assert problems(data=data, overrides=[override]) == [line]


def test_missing_file(tmp_path):
    path = tmp_path / "absent.yaml"
    assert problems(path=path) == [f"{path}: file not found"]


def test_invalid_yaml(tmp_path):
    path = write(tmp_path, "solver: {dt: 0.1\nname: x\n")
    lines = problems(path=path)
    assert len(lines) == 1
    assert lines[0].startswith(f"{path}: not valid YAML: ")
    assert "line" in lines[0]


def test_duplicate_key_is_invalid_yaml(tmp_path):
    path = write(tmp_path, "solver:\n  dt: 0.1\n  dt: 0.2\n")
    (line,) = problems(path=path)
    assert line.startswith(f"{path}: not valid YAML: duplicate key 'dt'")


def test_top_level_must_be_a_mapping(tmp_path):
    path = write(tmp_path, "- 1\n- 2\n")
    assert problems(path=path) == [f"{path}: top level must be a mapping (got [1, 2])"]


def test_resolved_yaml_round_trips(tmp_path):
    spec = load_spec(write(tmp_path, FULL_EXAMPLE), ["solver.dt=0.05"])
    text = resolved_yaml(spec)
    assert "recovery_rate: 0.2" in text  # defaults are filled in
    assert load_spec(data=yaml.safe_load(text)) == spec


def test_config_hash_is_stable_and_sensitive():
    base = config_hash(load_spec())
    assert re.fullmatch(r"[0-9a-f]{16}", base)
    assert config_hash(load_spec()) == base
    # Spelling a default out, or an int for a float, resolves to the same spec.
    assert config_hash(load_spec(data={"solver": {"dt": 0.1, "theta": 0.5}})) == base
    assert config_hash(load_spec(overrides=["contact.e_pp=0"])) == base
    assert config_hash(load_spec(overrides=["solver.dt=0.05"])) != base
    assert config_hash(load_spec(overrides=["packing.phi=0.8"])) != base
    assert config_hash(load_spec(overrides=["packing.phi=0.8"])) != config_hash(
        load_spec(overrides=["packing.phi=0.7"])
    )


def test_config_hash_of_a_run_written_before_later_keys_is_unchanged():
    """A run's id and its --resume check are its config hash: a key added since it ran
    (``compression.ramp_time`` at 0, the packing keys of NEW_PACKING_KEYS at None) must
    leave the hash of its spec as it was. Reference: the hash the committed 3D run
    docs/data/first3d/dodecahedra500 recorded when it ran, from its own resolved spec."""
    import json
    from pathlib import Path

    summary = json.loads((Path(__file__).resolve().parents[2] / "docs" / "data" / "first3d"
                          / "dodecahedra500" / "summary.json").read_text())
    assert "ramp_time" not in summary["spec_yaml"]
    spec = load_spec(data=yaml.safe_load(summary["spec_yaml"]))
    assert config_hash(spec) == summary["config_hash"] == "070cd1fcf57cde94"


# --- cohesion (docs/model.md sections 5 and 6) --------------------------------------------


def test_cohesion_defaults():
    cohesion = load_spec(data={"cohesion": {}}).cohesion
    assert cohesion == CohesionSpec()
    assert (cohesion.E, cohesion.nu, cohesion.sigma_r) == (1.0, 0.25, 5e-3)
    assert cohesion.sigma_r_t is None and cohesion.z is None
    assert (cohesion.R_over_r, cohesion.damping_ratio, cohesion.n_pts) == (1.0, 1.0, 2)
    assert cohesion.section == "diameter" and cohesion.displacement == "paper"
    assert cohesion.sliver_rule == "mirror" and cohesion.max_bond_length_factor == 2.5


def test_cohesion_shear_strength_defaults_to_the_papers_choice():
    # docs/model.md section 5.6: sigma_r_t = sigma_r / (2 (1 + nu)), so both thresholds equal
    # l0 sigma_r / E.
    assert CohesionSpec(sigma_r=5e-3, nu=0.25).shear_strength == pytest.approx(2e-3)
    assert CohesionSpec(sigma_r=5e-3, sigma_r_t=1e-3).shear_strength == 1e-3


@pytest.mark.parametrize(
    "key, value, line",
    [
        ("R_over_r", -0.5, "cohesion.R_over_r: must be >= 0 (got -0.5)"),
        ("E", 0, "cohesion.E: must be > 0 (got 0)"),
        ("E", -1.0, "cohesion.E: must be > 0 (got -1.0)"),
        ("nu", 0.6, "cohesion.nu: must be < 0.5 (got 0.6)"),
        ("nu", 0.5, "cohesion.nu: must be < 0.5 (got 0.5)"),
        ("nu", -1, "cohesion.nu: must be > -1 (got -1)"),
        ("sigma_r", 0, "cohesion.sigma_r: must be > 0 (got 0)"),
        ("sigma_r", -5e-3, "cohesion.sigma_r: must be > 0 (got -0.005)"),
        ("sigma_r_t", 0.0, "cohesion.sigma_r_t: must be > 0 (got 0.0)"),
        ("z", -1, "cohesion.z: must be >= 0 (got -1)"),
        ("section", "area",
         "cohesion.section: must be one of diameter, voronoi, radius, edge (got 'area')"),
        ("damping_ratio", -0.1, "cohesion.damping_ratio: must be >= 0 (got -0.1)"),
        (
            "displacement",
            "lagrangian",
            "cohesion.displacement: must be one of objective, paper (got 'lagrangian')",
        ),
        ("n_pts", 0, "cohesion.n_pts: must be >= 1 (got 0)"),
        ("n_pts", 3, "cohesion.n_pts: 1 or 2 in 2D (3 is the 3D law's: dimension 3) (got 3)"),
        ("n_pts", 4, "cohesion.n_pts: must be <= 3 (got 4)"),
        ("max_bond_length_factor", 0, "cohesion.max_bond_length_factor: must be > 0 (got 0)"),
        (
            "sliver_rule",
            "hull",
            "cohesion.sliver_rule: must be one of mirror, length, none (got 'hull')",
        ),
        ("Rr", 1.0, "cohesion.Rr: unknown key (got 1.0)"),
    ],
)
def test_each_cohesion_bound_is_refused_with_one_line(tmp_path, key, value, line):
    path = write(tmp_path, yaml.safe_dump({"cohesion": {key: value}}))
    assert problems(path=path) == [line]
    assert LINE_FORMAT.match(line)


def test_cohesion_bounds_themselves_are_accepted():
    cohesion = load_spec(
        data={"cohesion": {"R_over_r": 0, "z": 0, "nu": -0.99, "damping_ratio": 0, "n_pts": 1,
                           "section": "voronoi"}}
    ).cohesion
    assert cohesion.R_over_r == 0.0 and cohesion.z == 0.0 and cohesion.n_pts == 1


def test_the_radius_section_refuses_cohesion_points_at_the_centres():
    """section radius takes S = 2 R / n_pts: at R_over_r = 0 the bonds would have no
    stiffness (a sample packed with another R_over_r compressed silently without paste)."""
    with pytest.raises(SpecError) as err:
        load_spec(None, ["cohesion.R_over_r=0", "cohesion.section=radius"])
    assert err.value.lines == ["cohesion.section: must be diameter or voronoi when R_over_r "
                               "is 0 (radius takes S = 2 R / n_pts, which is then 0) "
                               "(got 'radius')"]
    # the default, diameter (S = 2 min(r_i, r_j) / n_pts), keeps its paste at R/r = 0
    assert load_spec(None, ["cohesion.R_over_r=0"]).cohesion.section == "diameter"


def test_cohesion_options_by_override():
    spec = load_spec(
        overrides=[
            "cohesion.section=radius",
            "cohesion.displacement=paper",
            "cohesion.sliver_rule=length",
            "cohesion.z=4.5",
            "cohesion.sigma_r_t=2e-3",
        ]
    )
    cohesion = spec.cohesion
    assert (cohesion.section, cohesion.displacement, cohesion.sliver_rule) == (
        "radius",
        "paper",
        "length",
    )
    assert cohesion.z == 4.5 and cohesion.sigma_r_t == 2e-3


def test_cohesion_resolves_into_the_yaml_and_the_hash():
    spec = load_spec(data={"cohesion": {"E": 1}})
    assert load_spec(data=yaml.safe_load(resolved_yaml(spec))) == spec
    assert "sliver_rule: mirror" in resolved_yaml(spec)
    assert config_hash(spec) == config_hash(load_spec(data={"cohesion": {}}))
    assert config_hash(spec) != config_hash(load_spec())  # no cohesion at all
    assert config_hash(spec) != config_hash(load_spec(overrides=["cohesion.R_over_r=2"]))


@pytest.mark.parametrize("key, value, message", [
    ("packing.phi", "0.0", "packing.phi: must be > 0 (got 0.0)"),
    ("packing.phi", "1.0", "packing.phi: must be < 1 (got 1.0)"),
    ("packing.n_particles", "1", "packing.n_particles: must be >= 2 (got 1)"),
    ("packing.aspect_ratio", "0", "packing.aspect_ratio: must be > 0 (got 0)"),
    ("packing.size_range", "[1.5, 0.5]",
     "packing.size_range: must be two increasing finite sizes > 0 (got [1.5, 0.5])"),
    ("packing.shape", "circle",
     "packing.shape: must be one of disc, triangle, square, pentagon, hexagon, polygon, "
     "random_convex, mixture, voronoi, sphere, tetrahedron, cube, octahedron, "
     "dodecahedron, icosahedron (got 'circle')"),
    ("compression.eps_max", "0", "compression.eps_max: must be > 0 (got 0)"),
    ("compression.record_every", "0", "compression.record_every: must be >= 1 (got 0)"),
])
def test_packing_and_compression_bounds(key, value, message):
    """The issue-4 and issue-5 inputs are refused as the README says (exit status 2), one
    line each."""
    with pytest.raises(SpecError) as err:
        load_spec(data={"packing": {}, "compression": {}}, overrides=[f"{key}={value}"])
    assert err.value.lines == [message]
