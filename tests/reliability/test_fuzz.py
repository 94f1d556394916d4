"""Fuzzing the spec loader and the command line's refusals (issue 19).

Hypothesis generates specs (YAML text: random keys, real and made-up, at random depths;
values of every type, non-finite numbers, long strings, nested lists and mappings;
anchors and aliases, up to alias bombs) and ``--set`` overrides. For every case:

- ``load_spec`` returns a spec or raises :class:`SpecError`, never anything else;
- it answers within 2 s and allocates at most 200 MB on the way;
- a refused spec given to ``cdem pack`` exits with status 2, one line per problem, no
  traceback, and writes nothing.

A few hundred cases run in the default suite; ``python -m pytest -m slow`` runs
thousands.
"""

from __future__ import annotations

import time
import tracemalloc

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from cdem.cli import app
from cdem.errors import SpecError
from cdem.spec import ExperimentSpec, load_spec

SECTIONS = {name: sorted(field.annotation.model_fields)
            if hasattr(field.annotation, "model_fields") else []
            for name, field in ExperimentSpec.model_fields.items()}
for name, field in ExperimentSpec.model_fields.items():
    for candidate in getattr(field.annotation, "__args__", ()):
        if hasattr(candidate, "model_fields"):
            SECTIONS[name] = sorted(candidate.model_fields)

# Printable text mostly (YAML refuses control characters up front); raw noise below.
printable = st.characters(min_codepoint=32, max_codepoint=0x2FFF, exclude_categories=("Cs", "Cc"))
words = st.text(alphabet=printable, max_size=30)
scalar = st.one_of(
    st.none(), st.booleans(), st.integers(-10**12, 10**12),
    st.floats(allow_nan=True, allow_infinity=True), st.floats(0.0, 2.0),
    words, st.text(alphabet=printable, min_size=200, max_size=2000),
    st.sampled_from(["1e-3", "0x10", ".inf", "-.nan", "~", "yes", "no", "null", "[]", "{}"]))
value = st.recursive(scalar, lambda inner: st.one_of(
    st.lists(inner, max_size=6),
    st.dictionaries(st.text(alphabet=printable, max_size=8), inner, max_size=4)),
    max_leaves=20)
real_key = st.sampled_from([(s, k) for s, keys in SECTIONS.items() for k in keys or [None]])
made_up = st.tuples(st.text(alphabet=printable, min_size=1, max_size=10),
                    st.text(alphabet=printable, max_size=10))


def _yaml_scalar(v) -> str:
    import yaml

    return yaml.safe_dump(v, default_flow_style=True, width=10**6).strip().removesuffix("...")


@st.composite
def spec_text(draw) -> str:
    """A YAML document: entries of real or made-up keys, and sometimes anchors and
    aliases (an alias bomb of random fan-out and depth)."""
    lines = []
    for section, key in draw(st.lists(st.one_of(real_key, made_up), max_size=8)):
        v = _yaml_scalar(draw(value))
        if key is None or key == "":
            lines.append(f"{section}: {v}")
        else:
            lines.append(f"{section}:\n  {key}: {v}")
    if draw(st.booleans()):
        fan, depth = draw(st.integers(1, 12)), draw(st.integers(1, 9))
        lines.append("l0: &l0 [" + ", ".join(['"x"'] * fan) + "]")
        for k in range(1, depth):
            lines.append(f"l{k}: &l{k} [" + ", ".join([f"*l{k - 1}"] * fan) + "]")
        target = draw(st.sampled_from(["name", "seed", "packing", "solver"]))
        lines.append(f"{target}: *l{depth - 1}")
    text = "\n".join(lines)
    if draw(st.integers(0, 4)) == 0:  # raw noise somewhere
        cut = draw(st.integers(0, len(text)))
        text = text[:cut] + draw(st.text(max_size=20)) + text[cut:]
    return text


override = st.one_of(
    st.builds(lambda kv, v: f"{kv[0]}.{kv[1]}={_yaml_scalar(v)}" if kv[1] else
              f"{kv[0]}={_yaml_scalar(v)}", real_key, value),
    st.text(alphabet=printable, max_size=40))


def _check(tmp_path, text, overrides):
    config = tmp_path / "fuzz.yaml"
    config.write_text(text, encoding="utf-8")
    tracemalloc.start()
    t0 = time.process_time()  # CPU time: the bound must not read the machine's load
    try:
        load_spec(config, overrides)
        refused = None
    except SpecError as err:
        refused = err
    finally:
        seconds = time.process_time() - t0
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert seconds < 2.0, seconds
    assert peak < 200e6, peak
    if refused is None:
        return
    assert refused.lines and all(line and "\n" not in line for line in refused.lines)
    out = tmp_path / "out"
    args = ["pack", str(config), "-o", str(out), "--quiet"]
    for o in overrides:
        args += ["--set", o]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2, (result.exit_code, result.output)
    assert "Traceback" not in result.output
    assert not out.exists()


def fuzz(n):
    return settings(max_examples=n, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])


@fuzz(150)
@given(text=spec_text(), overrides=st.lists(override, max_size=3))
def test_fuzzed_specs_are_accepted_or_refused_in_one_line(tmp_path, text, overrides):
    _check(tmp_path, text, overrides)


@pytest.mark.slow
@fuzz(4000)
@given(text=spec_text(), overrides=st.lists(override, max_size=3))
def test_fuzzed_specs_many(tmp_path, text, overrides):
    _check(tmp_path, text, overrides)
