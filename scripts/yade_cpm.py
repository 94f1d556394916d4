# ruff: noqa: F821 (the names of YADE's namespace: O, CpmMat, sphere, the engines)
"""YADE's side of ``scripts/compare_yade.py``: a CpmMat uniaxial compression of given
spheres, run inside YADE (Debian package ``yade``), one process:

    CDEM_YADE_IN=in.json CDEM_YADE_OUT=out.json yade -n -x -j 2 scripts/yade_cpm.py

``in.json``: ``centres (n, 3)``, ``radii (n,)`` [d], ``young``, ``poisson``, ``sigma_t``,
``eps_crack_onset``, ``rel_ductility``, ``friction``, ``density``, ``strain_rate`` [1/t0],
``damping``, ``dt_safety``, ``int_radius``, ``record_every``, ``eps_max``, ``stop_fraction``.
The setup is YADE's own concrete example's (``examples/concrete/uniax.py``): bonds made
at the first step between spheres closer than ``int_radius`` times their radii sum,
the interaction radius then reset to 1; the sample's end layers driven by
``UniaxialStrainer`` (both ends, ``asymmetry`` 0) along z; the time step
``dt_safety x PWaveTimeStep``; ``NewtonIntegrator`` with YADE's non-viscous
``damping``. Every ``record_every`` steps a row ``(step, strain, stress)`` (compression
positive); stopped when the stress falls below ``stop_fraction`` of its peak after it, or
at ``eps_max``. ``out.json``: the rows, ``dt``, the bonds at the start, the wall time of
each chunk of steps, ``threads``.
"""

import json
import os
import time

import numpy as np

params = json.load(open(os.environ["CDEM_YADE_IN"]))
out_path = os.environ["CDEM_YADE_OUT"]

mat = O.materials.append(CpmMat(
    young=params["young"], poisson=params["poisson"], frictionAngle=np.arctan(params["friction"]),
    density=params["density"], sigmaT=params["sigma_t"],
    epsCrackOnset=params["eps_crack_onset"], relDuctility=params["rel_ductility"]))
for c, r in zip(params["centres"], params["radii"], strict=True):
    O.bodies.append(sphere(tuple(c), float(r), material=mat))
features = uniaxialTestFeatures(axis=2)
O.dt = params["dt_safety"] * PWaveTimeStep()
r_int = params["int_radius"]
O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(aabbEnlargeFactor=r_int, label="aabb")],
                          verletDist=0.05 * float(np.min(params["radii"]))),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom(interactionDetectionFactor=r_int,
                                               label="geom")],
                    [Ip2_CpmMat_CpmMat_CpmPhys()], [Law2_ScGeom_CpmPhys_Cpm()]),
    NewtonIntegrator(damping=params["damping"]),
    UniaxialStrainer(strainRate=-abs(params["strain_rate"]), axis=2, asymmetry=0,
                     posIds=features["posIds"], negIds=features["negIds"],
                     crossSectionArea=features["area"], blockDisplacements=False,
                     blockRotations=False, setSpeeds=True, label="strainer"),
]
O.step()   # the bonds: spheres within int_radius x their radii sum
geom.interactionDetectionFactor = 1.0
aabb.aabbEnlargeFactor = 1.0
bonds = sum(1 for i in O.interactions if i.isReal)
rows, chunks = [], []
peak = 0.0
every = int(params["record_every"])
while True:
    t0 = time.perf_counter()
    O.run(every, True)
    chunks.append(time.perf_counter() - t0)
    strain, stress = -strainer.strain, -strainer.avgStress
    rows.append((O.iter, strain, stress))
    peak = max(peak, stress)
    if (peak > 0 and stress < params["stop_fraction"] * peak) or strain > params["eps_max"]:
        break
json.dump({"rows": rows, "dt": O.dt, "bonds": bonds, "chunk_s": chunks,
           "record_every": every, "threads": int(os.environ.get("OMP_NUM_THREADS", "1")),
           "n_bodies": len(O.bodies), "area": features["area"]}, open(out_path, "w"))
