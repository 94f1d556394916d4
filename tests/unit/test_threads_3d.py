"""The 3D parallel twins (narrow phase on two pair groups, free velocity, Delassus fill,
Gauss-Seidel groups, residual) give the numbers of one thread, bit for bit."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from validation.cases_3d import pile_scene


@pytest.mark.slow  # compiles the threaded 3D kernels
def test_two_threads_give_the_trajectories_of_one():
    """A 60-grain pile (polyhedra and their patches, planes) stepped until its grains
    touch, on one and on two threads: positions, orientations, velocities and the step
    statistics compared exactly."""
    runs = []
    old = numba.get_num_threads()
    try:
        for threads in (1, 2):
            numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
            scene = pile_scene(n=60, seed=3, h=5e-3)
            scene.step(400)
            runs.append((scene.positions, scene.principal_orientations, scene.velocities,
                         scene.omegas, scene.step_stats.to_numpy()))
    finally:
        numba.set_num_threads(old)
    assert runs[0][4][-1, 3] > 50  # contact rows at the end
    for a, b in zip(runs[0], runs[1], strict=True):
        np.testing.assert_array_equal(a, b)


def test_the_sphere_pile_starts_off_its_columns_without_overlap():
    """The benchmark's sphere pile (validation.cases_3d.pile_scene, spheres=True) starts
    off the grid's columns (on them the spheres landed in stacked columns, one contact a
    sphere, and no heap formed), and no two spheres overlap at the start."""
    from scipy.spatial.distance import pdist

    scene = pile_scene(n=90, seed=1, spheres=True)
    pos = scene.positions[5:]            # after the five planes
    assert pdist(pos).min() > 1.0       # radius 0.5: no overlap
    per_layer = 9                        # ceil(sqrt(90 / 10)) = 3 a row
    below, above = pos[:per_layer], pos[per_layer:2 * per_layer]
    assert np.abs(above[:, :2] - below[:, :2]).max() > 0.01   # not one column
