"""Debris: a grain far out of a broken sample is frozen, not an instability.

``Scene.freeze`` stops a body for good (velocity 0, prescribed from then on) in the
compiled state; a free body beside it moves on as before (free flight is exact in
Moreau-Jean: round-off tolerance). The compression freezes grains beyond
``LOST_FACTOR`` box sides (a 1000-grain run lost one at strain 0.0087, past its peak,
and used to stop as an instability).
"""

import numpy as np
import pytest

from cdem import Scene


def test_freeze_stops_a_body_and_leaves_the_others_alone():
    scene = Scene(dt=0.01)
    a = scene.add_disc(0.5, (0.0, 0.0), velocity=(1.0, 0.0))
    b = scene.add_disc(0.5, (10.0, 0.0), velocity=(0.0, 2.0))
    scene.step(10)
    scene.freeze([a])
    where = scene.positions[a].copy()
    scene.step(100)
    assert np.array_equal(scene.positions[a], where)
    assert np.array_equal(scene.velocities[a], [0.0, 0.0])
    assert scene.positions[b] == pytest.approx([10.0, 2.0 * 110 * 0.01], abs=1e-12)
    scene.apply_force(a, (5.0, 0.0))  # a recompiled scene keeps it frozen
    scene.add_disc(0.5, (20.0, 0.0))
    scene.step(10)
    assert np.array_equal(scene.positions[a], where)


def test_compression_freezes_a_lost_grain(tmp_path):
    from cdem import api
    from cdem.experiments.uniaxial import LOST_FACTOR, Compression
    from cdem.io.sample import read_sample
    from cdem.progress import Progress
    from cdem.spec import load_spec

    spec = load_spec(None, data={"name": "d", "packing": {"n_particles": 40, "phi": 0.8},
                                 "cohesion": {"z": 6.0},
                                 "compression": {"max_steps": 10, "record_every": 10}})
    sample = read_sample(api.pack(spec, out=tmp_path, quiet=True))
    run = Compression(spec, sample, tmp_path, Progress(quiet=True))
    run.scene.step(1)
    x0, y0, x1, y1 = run.box0
    far = 1.5 * LOST_FACTOR * max(x1 - x0, y1 - y0)
    run.scene.engine.bodies.pos[3] = (x1 + far, y1)
    run.scene.engine.bodies.vel[3] = (0.01, 0.0, 0.0)
    run.last = run.row()
    run.check_stable()  # no InstabilityError
    assert run.debris.tolist() == [3]
    run.scene.step(5)
    assert run.scene.positions[3].tolist() == [x1 + far, y1]
