"""The same scene gives the same numbers in another process.

The critical step of a bonded scene comes from a Lanczos iteration (ARPACK), whose
default start vector is random: it made ``critical_dt`` differ in its last digits from
one process to the next (and with it the validation catalogue's energy rows, whose step
is a fraction of it). With a fixed start vector two processes agree bit for bit.
"""

import subprocess
import sys

CODE = """
import numpy as np
from cdem import Scene
from cdem.prep.network import bond_delaunay
rng = np.random.default_rng(3)
scene = Scene(dt=0.05)
for k in range(60):
    scene.add_disc(rng.uniform(0.3, 0.6), (1.2 * (k % 8), 1.2 * (k // 8)))
bond_delaunay(scene, section="voronoi")
print(repr(scene.critical_dt("none")), repr(scene.critical_dt("explicit")))
"""


def test_critical_dt_is_the_same_in_two_processes():
    runs = [subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True,
                           check=True).stdout for _ in range(2)]
    assert runs[0] == runs[1] and runs[0].strip()
