"""The README's 3D example (its third Python block) runs as written and gives what its
comments say."""

from __future__ import annotations

import numpy as np

from tests.unit.test_readme import _blocks


def test_the_3d_readme_block_runs_as_written():
    block = next(b for b in _blocks() if "Scene3D" in b)
    namespace: dict = {}
    exec(compile(block, "README.md 3D block", "exec"), namespace)
    s = namespace["s"]
    # the weights (g = 1): a sphere of radius 0.5 (pi / 6) and a unit cube, and the
    # cube's moment about the plane's point (2, 0, 0) x (0, 0, -1) = (0, 2, 0)
    weight = np.pi / 6.0 + 1.0
    np.testing.assert_allclose(s.reaction(namespace["w"]), [0, 0, -weight, 0, 2.0, 0],
                               atol=1e-6)
    cf = s.contacts()
    assert (cf.body_j == namespace["b"]).sum() == 4
