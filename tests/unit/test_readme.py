"""The README's Python examples run as written, and say what they give."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

README = Path(__file__).resolve().parents[2] / "README.md"


def _blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)


def test_the_readme_has_its_examples():
    assert len(_blocks()) >= 2


@pytest.mark.parametrize("k", range(2))
def test_a_readme_block_runs_as_written(k):
    namespace: dict = {}
    exec(compile(_blocks()[k], f"README.md block {k}", "exec"), namespace)
    scene = namespace["scene"]
    if k == 0:
        # the weight of the grains at rest: a pentagon of circumradius 0.5 (area
        # 5/2 R^2 sin 72 deg) and a disc of radius 0.5, density 1, g = 1, as the README
        # says; the moment of the disc's weight about the wall's centre (x = 2)
        weight = 2.5 * 0.25 * np.sin(np.radians(72.0)) + np.pi * 0.25
        np.testing.assert_allclose(scene.reaction(namespace["w"]),
                                   [0.0, -weight, -2.0 * np.pi * 0.25], atol=1e-6)
        assert list(scene.step_stats.columns)[:3] == ["iterations", "change", "residual"]
    else:
        assert len(namespace["ids"]) == 2 and scene.bonds().alive.all()
        assert namespace["stats"]["n_full"] == 12
