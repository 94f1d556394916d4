"""Uniaxial compression of a bonded 3D sample, first version (docs/model.md section 11.2).

:func:`compress3d`: the packed grains (spheres or polyhedra) between two square platens
(driven boxes, the bottom fixed, the top descending at ``velocity``, from rest over
``ramp_time`` when given), the four lateral
faces free, the Delaunay network bonded (``Scene3D.bond_delaunay``) after the top platen
is seated on the sample (before bonding it descends until it carries ``seat_stress x
E``, resting on the grains the packing cut or seated at its lid), stepped until ``eps_max`` or
until the stress falls below ``stop_fraction`` of its peak after the peak (2D's rule:
the peak of the rows where the bottom platen carries at least half the top's load, so
that the start-up transient on the top platen is no peak). Every ``record_every`` steps
a row: ``step, strain`` (the platens' approach over the initial height), ``stress_top,
stress_bottom`` (each platen's mean vertical reaction over the interval, over ``W^2``,
compression positive; ``stress_mismatch_mean`` their difference), ``lateral_x,
lateral_y`` (the central band's lateral strains, expansion positive: the least-squares
slopes of the displacements of the grains in the middle third of the height against
their initial positions), ``broken_fraction, broken_tension, broken_shear``. The
summary's ``E_M``, ``nu_M_x``, ``nu_M_y`` and the peak come from
:func:`cdem.analysis.stress_strain.macroscopic` (2D's fit, on each lateral direction);
``nu_M`` is the mean of the two.
"""

from __future__ import annotations

import math
import time

import numpy as np

from cdem.analysis.stress_strain import macroscopic
from cdem.engine import layout as L
from cdem.engine.laws.cohesion import CohesionParams
from cdem.experiments.uniaxial import past_peak, quasi_static, ramp_chunk, ramp_steps
from cdem.prep.packing3d import WALL_THICKNESS, Packed3D, add_grains, platen_box
from cdem.scene3d import Scene3D

# Seating, before bonding: the top platen descends (grains free, no bonds) until its mean
# reaction over a record interval reaches this share of E times the section, so that the
# platens rest on the sample's top and bottom grains.
SEAT_STRESS = 1e-5
SEAT_SPEED_FACTOR = 10.0
SEAT_MAX_TRAVEL = 1.0   # [d]
SEAT_EVERY = 20
# A row's columns after ``step`` and their units (run.h5's observables).
ROW_UNITS = {"strain": "1", "stress_top": "E_mu", "stress_bottom": "E_mu",
             "stress_mismatch_mean": "E_mu", "lateral_x": "1", "lateral_y": "1",
             "broken_fraction": "1", "broken_tension": "1", "broken_shear": "1"}


def _seat(scene, top, bottom, grains, force, velocity):
    """Lower the top platen at ``SEAT_SPEED_FACTOR x velocity`` until its reaction reaches
    ``force`` (or ``SEAT_MAX_TRAVEL``), then stop everything and let the grains settle."""
    speed = SEAT_SPEED_FACTOR * velocity
    steps = int(SEAT_MAX_TRAVEL / (speed * scene.dt))
    scene.set_velocity(top, (0.0, 0.0, -speed))
    scene.track_reactions([top])
    done = 0
    while done < steps:
        scene.step(SEAT_EVERY)
        done += SEAT_EVERY
        if scene.mean_reaction(top)[2] >= force:
            break
        scene.track_reactions([top])
    scene.set_velocity(top, (0.0, 0.0, 0.0))
    for b in grains:
        scene.set_velocity(int(b), (0.0, 0.0, 0.0))
    scene.step(SEAT_EVERY)
    for b in grains:
        scene.set_velocity(int(b), (0.0, 0.0, 0.0))


def _band_strains(ref, now):
    """The slopes of the x and y displacements against the initial x and y."""
    out = []
    for a in (0, 1):
        x = ref[:, a] - ref[:, a].mean()
        u = now[:, a] - ref[:, a]
        out.append(float((x * (u - u.mean())).sum() / (x * x).sum()))
    return out


def compress3d(packed: Packed3D, cohesion: CohesionParams, *, mu_pp=0.3, mu_pw=0.5, dt=0.1,
               velocity=2e-5, eps_max=0.01, stop_fraction=0.3, record_every=100,
               section="diameter", z=None, seed=0, displacement="objective",
               damping="auto", tol=1e-4, max_iter=200, progress=None, on_end=None,
               seat_stress=SEAT_STRESS, max_steps=None, snapshot_every=None,
               on_snapshot=None, checkpoint_every=None, on_checkpoint=None, resume=None,
               ramp_time=0.0):
    """Compress ``packed`` (the module docstring). Returns ``(rows, summary)``: the rows as
    a pandas DataFrame, the summary a dict (``E_M, E_M_r2, nu_M_x, nu_M_y, nu_M,
    peak_stress, peak_strain, final broken fractions, network, steps, stop_reason
    (post_peak, eps_max or max_steps: at most ``max_steps`` steps of compression when
    given), wall_s, damping``). ``on_end(scene)`` is called with the scene at the end
    (its breakages, bonds, positions). ``on_snapshot(scene, step)``, when given, is called
    once bonded (step 0), at the first record at or after every ``snapshot_every`` steps
    of compression, and at the end. ``on_checkpoint(state)`` is called at the first
    record at or after every ``checkpoint_every`` steps, after that record's
    ``progress`` and snapshot, with the run's whole state (a dict holding the scene;
    picklable): given back as ``resume`` (with the same arguments otherwise), the run
    continues from it and gives the rows it would have given uninterrupted. ``ramp_time``
    [t0]: the top platen's speed rises linearly from 0 to ``velocity`` over that time
    (2D's ``compression.ramp_time``), else it moves at ``velocity`` from the first step."""
    import pandas as pd

    if resume is None:
        st = _start(packed, cohesion, mu_pp, mu_pw, dt, velocity, eps_max, record_every,
                    section, z, seed, displacement, damping, tol, max_iter, seat_stress,
                    max_steps, ramp_steps(ramp_time, dt))
        if on_snapshot is not None:
            on_snapshot(st["scene"], 0)
            st["snapped"] = 0
    else:
        st = resume
    scene, top, bottom = st["scene"], st["top"], st["bottom"]
    grains, band, ref, h0, area = st["grains"], st["band"], st["ref"], st["h0"], st["area"]
    rows = st["rows"]
    t0, wall0 = time.perf_counter(), st["wall_s"]
    ramp = st.setdefault("ramp", ramp_steps(ramp_time, dt))   # (a resumed run: its own)
    while st["steps"] < st["limit"]:
        if ramp and st["steps"] <= ramp:   # the ramp's chunks, then full speed
            done = 0
            while done < record_every:
                m, share = ramp_chunk(st["steps"] + done, record_every - done, ramp)
                scene.set_velocity(top, (0.0, 0.0, -share * velocity))
                scene.step(m)
                done += m
        else:
            scene.step(record_every)
        st["steps"] += record_every
        steps = st["steps"]
        f_bottom = scene.mean_reaction(bottom)[2]
        f_top = scene.mean_reaction(top)[2]
        scene.track_reactions([bottom, top])
        gap = scene.positions[top][2] - scene.positions[bottom][2] - WALL_THICKNESS
        strain = (h0 - gap) / h0
        lat = _band_strains(ref, scene.positions[grains][band])
        state = scene.bond_states()   # not the bonds() table: 1e5 rows every record
        states = state == L.ALIVE
        nb = max(len(states), 1)
        row = {"step": steps, "strain": strain, "stress_top": f_top / area,
               "stress_bottom": -f_bottom / area,
               "stress_mismatch_mean": (f_top + f_bottom) / area,
               "lateral_x": lat[0], "lateral_y": lat[1],
               "broken_fraction": 1.0 - states.mean() if len(states) else 0.0,
               "broken_tension": float((state == L.BROKEN_TENSION).sum()) / nb,
               "broken_shear": float((state == L.BROKEN_SHEAR).sum()) / nb}
        rows.append(row)
        # 2D's post-peak stop: the peak of the rows where both platens carry the load
        if quasi_static({"stress_top_mean": row["stress_top"],
                         "stress_bottom_mean": row["stress_bottom"]}) and (
                row["stress_top"] > st["stop_peak"][0]):
            st["stop_peak"] = (row["stress_top"], steps)
        if progress is not None:
            progress(row)
        if on_snapshot is not None and snapshot_every and (
                steps // snapshot_every > st["snapped"] // snapshot_every):
            on_snapshot(scene, steps)
            st["snapped"] = steps
        if past_peak(row, st["stop_peak"], steps, stop_fraction):
            st["stop_reason"] = "post_peak"
            break
        if on_checkpoint is not None and checkpoint_every and (
                steps // checkpoint_every > st["checkpointed"] // checkpoint_every):
            st["checkpointed"] = steps
            st["wall_s"] = wall0 + time.perf_counter() - t0
            on_checkpoint(st)
    steps = st["steps"]
    if on_snapshot is not None and st["snapped"] != steps:
        on_snapshot(scene, steps)
    table = pd.DataFrame(rows)
    if on_end is not None:
        on_end(scene)
    fits = {}
    for a in ("x", "y"):
        t = table.rename(columns={f"lateral_{a}": "lateral_strain"})
        fits[a] = macroscopic(t)
    summary = {k: v for k, v in fits["x"].items() if not k.startswith("nu_M")}
    summary.update(nu_M_x=fits["x"]["nu_M"], nu_M_y=fits["y"]["nu_M"],
                   nu_M=0.5 * (fits["x"]["nu_M"] + fits["y"]["nu_M"]),
                   n_particles=len(grains), n_interactions=scene.n_interactions,
                   network=st["network"], steps=steps, stop_reason=st["stop_reason"],
                   wall_s=wall0 + time.perf_counter() - t0,
                   damping=scene.bond_damping_used, band_grains=int(band.sum()),
                   height=h0, width=st["width"])
    return table, summary


def _start(packed, cohesion, mu_pp, mu_pw, dt, velocity, eps_max, record_every, section, z,
           seed, displacement, damping, tol, max_iter, seat_stress, max_steps,
           ramp=0) -> dict:
    """The compression's scene, seated and bonded, and its loop's state at step 0."""
    width = packed.box[3]
    n = len(packed.radii)
    scene = Scene3D(dt=dt, tol=tol, max_iter=max_iter, seed=seed,
                    bond_displacement=displacement, bond_damping=damping)
    scene.set_friction("grain", "grain", mu_pp)
    scene.set_friction("grain", "platen", mu_pw)
    add_grains(scene, packed.positions, packed.radii, packed.vertices)
    height = packed.positions[:, 2]   # (``z`` is the coordination)
    if packed.vertices is None:
        top_z = float((height + packed.radii).max())
        bottom_z = float((height - packed.radii).min())
    else:
        grains_z = list(zip(height, packed.vertices, strict=True))
        top_z = max(float(h + v[:, 2].max()) for h, v in grains_z)
        bottom_z = min(float(h + v[:, 2].min()) for h, v in grains_z)
    centre = (0.5 * width, 0.5 * width)
    bottom = scene.add_polyhedron(platen_box(width), position=(*centre, bottom_z
                                                               - 0.5 * WALL_THICKNESS),
                                  material="platen", driven=True)
    top = scene.add_polyhedron(platen_box(width), position=(*centre, top_z
                                                            + 0.5 * WALL_THICKNESS),
                               material="platen", driven=True)
    grains = np.arange(n)
    area = width * width
    if seat_stress > 0:
        _seat(scene, top, bottom, grains, seat_stress * cohesion.E * area, velocity)
    network = scene.bond_delaunay(cohesion, bodies=grains, section=section, z=z, seed=seed)
    pos0 = scene.positions
    h0 = pos0[top][2] - pos0[bottom][2] - WALL_THICKNESS
    bottom_z = pos0[bottom][2] + 0.5 * WALL_THICKNESS
    mid = pos0[grains, 2]
    band = (mid > bottom_z + h0 / 3.0) & (mid < bottom_z + 2.0 * h0 / 3.0)
    scene.set_velocity(top, (0.0, 0.0, 0.0 if ramp else -velocity))
    scene.track_reactions([bottom, top])
    # (a ramp of ``ramp`` steps travels half the distance of as many steps at full speed)
    to_eps_max = int(math.ceil(eps_max * h0 / (velocity * dt) + 0.5 * ramp)) + record_every
    limit = to_eps_max if max_steps is None else min(to_eps_max, int(max_steps))
    return {"scene": scene, "top": top, "bottom": bottom, "grains": grains, "band": band,
            "ref": pos0[grains][band].copy(), "h0": h0, "area": area, "width": width,
            "network": network, "rows": [], "stop_peak": (-math.inf, 0), "steps": 0,
            "snapped": -1, "checkpointed": 0, "wall_s": 0.0, "limit": limit,
            "stop_reason": "eps_max" if limit == to_eps_max else "max_steps"}
