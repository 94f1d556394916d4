"""Uniaxial compression of a bonded sample between two platens (docs/model.md section 8).

The loading programme, between compiled chunks of ``record_every`` steps:

1. bottom platen fixed, top platen driven down at ``velocity`` (``V_c``; from rest over
   ``ramp_time`` when given); no gravity, no lateral walls, platen friction ``mu_pw``;
2. every chunk: one row of ``stress_strain.csv`` (strain ``(H0 - H) / H0``, the
   platens' stresses ``F / W0`` at the row's step and averaged over the steps since
   the last row (``_mean``: the impulse over the interval's duration), broken
   interactions by mode, contacts, kinetic energy, solver iterations and residual,
   the central band's lateral strain) and the same values as H5MD observables in
   ``run.h5``;
3. every ``snapshot_every`` steps a snapshot (positions, rotations, velocities,
   bond states, contact forces) and the breakage events so far;
4. every ``checkpoint_every`` steps the whole state goes to ``checkpoint.pkl``
   (atomically), from which ``--resume`` continues bit for bit;
5. stop at ``eps_max``, ``max_steps``, or when the top stress has fallen below
   ``stop_fraction`` of its peak after the peak.

An instability (non-finite state, a grain faster than :data:`RUNAWAY_SPEED`) stops
the run with :class:`InstabilityError`; every row and snapshot written so far stays in
the files. A grain that drifts farther than :data:`LOST_FACTOR` box sides out of the
sample is debris of a broken sample, not an instability: it is frozen where it is
(``Scene.freeze``) and counted (``n_debris`` in the summary).
"""

from __future__ import annotations

import csv
import math
import os
import pickle
import time
from pathlib import Path

import numpy as np

from cdem.analysis.band import LateralBand
from cdem.engine import layout as coh
from cdem.engine.laws.cohesion import break_displacements
from cdem.errors import InstabilityError
from cdem.prep.sample import PLATEN_THICKNESS
from cdem.run_state import atomic_bytes

COLUMNS = ("step", "time", "strain", "stress_top", "stress_bottom", "stress_mismatch",
           "broken_fraction", "broken_tension", "broken_shear", "n_broken", "n_contacts",
           "kinetic_energy", "solver_iterations", "solver_residual", "lateral_strain",
           "stress_top_mean", "stress_bottom_mean", "stress_mismatch_mean")
# The unit of each column (README, Units): "1" for a number or a ratio; stresses are
# forces per unit length, the kinetic energy per unit thickness.
UNITS = {"step": "1", "time": "t0", "stress_top": "E_mu", "stress_bottom": "E_mu",
         "stress_mismatch": "E_mu", "stress_top_mean": "E_mu", "stress_bottom_mean": "E_mu",
         "stress_mismatch_mean": "E_mu", "kinetic_energy": "E_mu d^2"}
# A grain faster than this [d / t0] means the run has blown up (V_c is ~1e-5).
RUNAWAY_SPEED = 1.0
# A grain farther outside the initial sample box than this many times the box's larger
# side is debris and is frozen (a fragment that spalls off after the peak drifts at
# ~1e-3 d/t0; such a grain, lost at strain 0.0087 on a 1000-grain sample, used to stop
# the run as an instability).
LOST_FACTOR = 1.0
CHECKPOINT = "checkpoint.pkl"


def auto_limits(sample, spec) -> tuple[float, float, float]:
    """What ``solver.dt: auto`` reads off a sample: the springs' and the damping
    treatment's predicted stable steps on the bonded sample, and the tension break
    displacement of the median ``l0`` (the bonded centres' distance), the law's
    :func:`cdem.engine.laws.cohesion.break_displacements`."""
    import warnings

    from cdem.prep.sample import scene_from_sample

    with warnings.catch_warnings():  # the provisional step is not the one run
        warnings.simplefilter("ignore", RuntimeWarning)
        scene, _, _ = scene_from_sample(sample, spec, dt=1.0)
        springs = scene.critical_dt("none")
        treatment = spec.cohesion.damping_treatment if spec.cohesion else "auto"
        damped = scene.critical_dt("implicit" if treatment == "auto" else treatment)
    coh = spec.cohesion
    if coh is not None and scene.n_interactions:
        ij = scene.bond_bodies
        pos = scene.positions
        l0 = float(np.median(np.hypot(*(pos[ij[:, 1]] - pos[ij[:, 0]]).T)))
        return springs, damped, break_displacements(coh.params, l0)[0]
    return springs, damped, math.inf


def auto_settings(sample, spec, calibration=None) -> dict:
    """``solver.dt: auto``: the step and tolerance :func:`cdem.stability.auto_step`
    gives this sample (:func:`auto_limits`) and loading for ``solver.error_budget``,
    with ``calibration`` rows instead of ``AUTO_CALIBRATION`` when given."""
    from cdem.spec import DEFAULT_ERROR_BUDGET
    from cdem.stability import auto_step

    springs, damped, break_displacement = auto_limits(sample, spec)
    try:
        budget = spec.solver.error_budget
        return auto_step(DEFAULT_ERROR_BUDGET if budget is None else budget, springs, damped,
                         spec.compression.velocity, break_displacement, calibration)
    except ValueError as err:
        from cdem.errors import SpecError

        raise SpecError([str(err)]) from None


# A row is quasi-static when the bottom platen carries at least this share of the top's
# load over the interval (the interval means; the benchmark's differ by < 3 %).
QUASI_STATIC_SHARE = 0.5


def quasi_static(row: dict) -> bool:
    """Whether both platens carry the load of ``row``: the bottom platen's interval-mean
    stress is at least :data:`QUASI_STATIC_SHARE` of the top's."""
    return row["stress_top_mean"] > 0 and (
        row["stress_bottom_mean"] >= QUASI_STATIC_SHARE * row["stress_top_mean"])


def past_peak(row: dict, stop_peak: tuple, step: int, fraction: float) -> bool:
    """The post-peak stop: the top stress is below ``fraction`` of ``stop_peak = (stress,
    step)``, the largest top stress of the quasi-static rows (:func:`quasi_static`), after
    that peak.

    The start of the loading hits the top platen before the elastic wave reaches the
    bottom one: at a small step the top's first rows peak and fall back while the bottom
    carries next to nothing (issue 29: a 500-grain run at dt 0.0125 stopped at step 250,
    its real peak never reached). Such rows are no state of the sample and cannot be its
    peak. Once both platens carry the load, the quasi-static peak is the top's peak.
    """
    stress, at = stop_peak
    return stress > 0 and step > at and row["stress_top"] < fraction * stress


# compression.ramp_time: within the ramp a run steps in chunks of at most this many steps,
# the top platen's speed set for each chunk at the ramp's value at the chunk's middle (a
# rise in steps whose travel is the linear ramp's).
RAMP_CHUNK = 10


def ramp_steps(ramp_time: float, dt: float) -> int:
    """The steps of a ramp of ``ramp_time`` [t0] at step ``dt`` (0: no ramp)."""
    return int(math.ceil(ramp_time / dt - 1e-9)) if ramp_time > 0 else 0


def ramp_chunk(step: int, m: int, ramp: int) -> tuple[int, float]:
    """The next chunk from ``step`` of at most ``m`` steps, cut to :data:`RAMP_CHUNK` and to
    the ramp's end while within a ramp of ``ramp`` steps, and the platen speed's share
    over it: 1 from the ramp's end on."""
    if step >= ramp:
        return m, 1.0
    m = min(m, RAMP_CHUNK, ramp - step)
    return m, (step + 0.5 * m) / ramp


class Compression:
    """One uniaxial compression run into directory ``out`` (see the module docstring)."""

    def __init__(self, spec, sample, out: Path, progress, clock=time.perf_counter):
        from cdem.prep.sample import scene_from_sample

        self.spec, self.sample, self.out = spec, sample, Path(out)
        self.progress, self.clock = progress, clock
        c = spec.compression
        self.auto_step = auto_settings(sample, spec) if spec.solver.dt == "auto" else None
        chosen = {} if self.auto_step is None else {k: self.auto_step[k] for k in ("dt", "tol")}
        self.scene, self.bottom, self.top = scene_from_sample(sample, spec, **chosen)
        self.ramp = ramp_steps(c.ramp_time, self.scene.dt)
        self.scene.set_velocity(self.top, (0.0, 0.0 if self.ramp else -c.velocity))
        # The platens' reactions summed over each recording interval (the _mean columns).
        self.scene.track_reactions([self.top, self.bottom])
        self.n = sample.n_particles
        x0, y0, x1, y1 = sample.box
        self.box0 = np.array(sample.box, float)
        self.H0, self.W0 = y1 - y0, x1 - x0
        self.band = LateralBand(sample.position, y0, y1)
        self.peak = (-math.inf, 0.0, 0)  # stress, strain, step
        self.stop_peak = (-math.inf, 0)  # the quasi-static peak: stress, step (past_peak)
        self.timing = {"steps": 0.0, "record": 0.0, "snapshot": 0.0, "checkpoint": 0.0}
        self.n_inter = self.scene.n_interactions
        self.debris = np.zeros(0, np.int64)  # grains frozen as debris (check_stable)

    # ------------------------------------------------------------- state
    def faces(self):
        half = 0.5 * PLATEN_THICKNESS
        pos = self.scene.positions
        return pos[self.bottom, 1] + half, pos[self.top, 1] - half

    def row(self) -> dict:
        s = self.scene
        y_lo, y_hi = self.faces()
        strain = (self.H0 - (y_hi - y_lo)) / self.H0
        top = s.reaction(self.top)[1] / self.W0        # grains push the top platen up
        bottom = -s.reaction(self.bottom)[1] / self.W0  # and the bottom one down
        top_mean = s.mean_reaction(self.top)[1] / self.W0  # over the steps since the last row
        bottom_mean = -s.mean_reaction(self.bottom)[1] / self.W0
        s.reset_mean_reactions()
        state = self.bond_states()
        n_t = int(np.count_nonzero(state == coh.BROKEN_TENSION))
        n_s = int(np.count_nonzero(state == coh.BROKEN_SHEAR))
        stats = s.last_step_stats
        frac = 1.0 / self.n_inter if self.n_inter else 0.0
        pos = s.positions[:self.n]
        return {"step": s.n_steps, "time": s.time, "strain": strain, "stress_top": top,
                "stress_bottom": bottom, "stress_mismatch": top - bottom,
                "broken_fraction": (n_t + n_s) * frac, "broken_tension": n_t * frac,
                "broken_shear": n_s * frac, "n_broken": n_t + n_s,
                "n_contacts": int(stats[coh.ST_ACTIVE]), "kinetic_energy": s.kinetic_energy(),
                "solver_iterations": int(stats[coh.ST_ITER]),
                "solver_residual": float(stats[coh.ST_RESIDUAL]),
                "lateral_strain": self.band.strain(pos), "stress_top_mean": top_mean,
                "stress_bottom_mean": bottom_mean,
                "stress_mismatch_mean": top_mean - bottom_mean}

    def bond_states(self) -> np.ndarray:
        """(nb,) alive / broken mode of every interaction."""
        return self.scene.bond_states()

    def check_stable(self):
        s = self.scene
        v = s.velocities[:self.n]
        speed = np.hypot(v[:, 0], v[:, 1])
        k = int(np.argmax(speed))
        where = f"at step {s.n_steps} (time {s.time:g}, strain {self.last['strain']:.5f})"
        if speed[k] > RUNAWAY_SPEED:
            x, y = s.positions[k]
            raise InstabilityError(f"instability {where}: grain {k} at ({x:.2f}, {y:.2f}) moves "
                                   f"at {speed[k]:.3g} d/t0 > {RUNAWAY_SPEED} (kinetic energy "
                                   f"{s.kinetic_energy():.3g})")
        pos = s.positions[:self.n]
        x0, y0, x1, y1 = self.box0
        far = LOST_FACTOR * max(x1 - x0, y1 - y0)
        out = ((pos[:, 0] < x0 - far) | (pos[:, 0] > x1 + far)
               | (pos[:, 1] < y0 - far) | (pos[:, 1] > y1 + far))
        out[self.debris] = False
        if out.any():  # debris of the broken sample: frozen where it is
            lost = np.flatnonzero(out)
            s.freeze(lost)
            self.debris = np.concatenate((self.debris, lost))

    # -------------------------------------------------------- checkpoints
    def save_checkpoint(self):
        blob = pickle.dumps({"scene": self.scene, "peak": self.peak,
                             "stop_peak": self.stop_peak, "timing": self.timing,
                             "band": self.band, "config_hash": self.config_hash,
                             "debris": self.debris},
                            protocol=pickle.HIGHEST_PROTOCOL)
        atomic_bytes(self.out / CHECKPOINT, blob)

    def load_checkpoint(self):
        with open(self.out / CHECKPOINT, "rb") as f:
            state = pickle.load(f)
        if state["config_hash"] != self.config_hash:
            raise ValueError("resume: the checkpoint belongs to another spec "
                             f"(got config hash {state['config_hash']}, spec {self.config_hash})")
        _check_layout(state["scene"])
        self.scene, self.peak = state["scene"], state["peak"]
        # A checkpoint written before the quasi-static peak was kept: the peak stands for it.
        self.stop_peak = state.get("stop_peak", (self.peak[0], self.peak[2]))
        self.timing, self.band = state["timing"], state["band"]
        self.debris = state.get("debris", np.zeros(0, np.int64))
        return self.scene.n_steps

    # ---------------------------------------------------------------- run
    def run(self, resume: bool, config_hash: str, spec_yaml: str, version: str) -> dict:
        from cdem.io.run_file import RunWriter

        self.config_hash = config_hash
        c = self.spec.compression
        out = self.out
        start_step = 0
        if resume:
            start_step = self.load_checkpoint()
        csv_path = out / "stress_strain.csv"
        rows = _read_rows(csv_path, start_step) if resume else []
        s = self.sample
        writer = RunWriter(out / "run.h5", spec_yaml=spec_yaml, seed=self.spec.seed,
                           version=version, config_hash=config_hash, vertices=s.vertices,
                           vstart=s.vstart, vcount=s.vcount, radius=s.radius,
                           bond_ij=self.scene.bond_bodies if self.n_inter else
                           np.zeros((0, 2), np.int64),
                           box=self.box0.reshape(2, 2), observables=list(COLUMNS[2:]),
                           units=UNITS, resume_step=start_step if resume else None)
        t_start = self.clock()
        reason = "max_steps"
        if resume:  # the table up to the checkpoint, atomically, then appended to
            _write_rows(csv_path, rows)
        try:
            with open(csv_path, "a" if resume else "w", newline="") as fh:
                table = csv.DictWriter(fh, fieldnames=COLUMNS)
                if not resume:
                    table.writeheader()
                    self.last = self.row()
                    self._record(table, fh, writer, self.last)
                    self._snapshot(writer)
                else:
                    self.last = rows[-1] if rows else self.row()
                self.progress.start("compress", c.max_steps)
                while self.scene.n_steps < c.max_steps:
                    step = self.scene.n_steps
                    m = min(every - step % every for every in
                            (c.record_every, c.snapshot_every, c.checkpoint_every))
                    m = min(m, c.max_steps - step)
                    if self.ramp and step <= self.ramp:   # the ramp's chunks, then full speed
                        m, share = ramp_chunk(step, m, self.ramp)
                        self.scene.set_velocity(self.top, (0.0, -share * c.velocity))
                    t0 = self.clock()
                    try:
                        self.scene.step(m)
                    except RuntimeError as err:  # non-finite state
                        raise InstabilityError(str(err)) from None
                    self.timing["steps"] += self.clock() - t0
                    step = self.scene.n_steps
                    recorded = step % c.record_every == 0 or step == c.max_steps
                    if recorded:
                        self.last = self.row()
                        self._record(table, fh, writer, self.last)
                        self.check_stable()
                    if step % c.snapshot_every == 0:
                        self._snapshot(writer)
                    if step % c.checkpoint_every == 0:
                        t0 = self.clock()
                        writer.flush()  # the file holds every row up to the checkpoint
                        self.save_checkpoint()
                        self.timing["checkpoint"] += self.clock() - t0
                    if not recorded:
                        continue
                    r = self.last
                    if r["stress_top"] > self.peak[0]:
                        self.peak = (r["stress_top"], r["strain"], step)
                    if quasi_static(r) and r["stress_top"] > self.stop_peak[0]:
                        self.stop_peak = (r["stress_top"], step)
                    end, why = self.expected_end(step, r)
                    self.progress.update(step, f"strain {r['strain']:.2e} stress "
                                         f"{r['stress_top']:.2e} broken {r['n_broken']} "
                                         f"(to {why})", total=end)
                    if r["strain"] >= c.eps_max:
                        reason = "eps_max"
                        break
                    if past_peak(r, self.stop_peak, step, c.stop_fraction):
                        reason = "post_peak"
                        break
                self.progress.done()
        finally:
            if writer.last_snapshot_step != self.scene.n_steps:  # the last state, once
                self._snapshot(writer)
            writer.close()
        self.wall_time = self.clock() - t_start
        return {"stop_reason": reason, "steps": int(self.scene.n_steps)}

    def broken_pairs(self) -> int:
        """Bonded pairs with at least one broken interaction."""
        if not self.n_inter:
            return 0
        broken = self.bond_states() != coh.ALIVE
        pairs = np.sort(self.scene.bond_bodies[broken], axis=1)
        return int(len(np.unique(pairs, axis=0)))

    def expected_end(self, step: int, r: dict) -> tuple[int, str]:
        """The step this run is expected to stop at and why: ``eps_max`` at the strain
        rate so far or, once the stress falls after the peak, the post-peak stop where
        the fall since the peak, at its mean rate, reaches ``stop_fraction`` of the
        peak; never past ``max_steps``."""
        c = self.spec.compression
        ends = [(c.max_steps, "max_steps")]
        if step > 0 and r["strain"] > 0:
            ends.append((int(c.eps_max * step / r["strain"]), "eps_max"))
        peak, _, peak_step = self.peak
        fall = peak - r["stress_top"]
        if c.stop_fraction > 0 and peak > 0 and step > peak_step and fall > 0.1 * peak:
            left = (r["stress_top"] - c.stop_fraction * peak) * (step - peak_step) / fall
            ends.append((step + max(int(left), 0), "the post-peak stop"))
        end, why = min(ends)
        return max(end, step), why

    def _record(self, table, fh, writer, r):
        t0 = self.clock()
        table.writerow(r)
        fh.flush()
        writer.write_observables(r["step"], r["time"], {k: float(r[k]) for k in COLUMNS[2:]})
        self.timing["record"] += self.clock() - t0

    def _snapshot(self, writer):
        t0 = self.clock()
        s = self.scene
        c = s.contacts()
        contacts = (np.column_stack((c.body_i, c.body_j, c.x, c.y, c.nx, c.ny, c.rn, c.rt))
                    if len(c) else np.zeros((0, 8)))
        alive = self.bond_states() == coh.ALIVE
        y_lo, y_hi = self.faces()
        box = np.array([[self.box0[0], y_lo], [self.box0[2], y_hi]])
        writer.write_snapshot(s.n_steps, s.time, s.positions[:self.n], s.angles[:self.n],
                              s.velocities[:self.n], s.omegas[:self.n], alive, box, contacts)
        if self.n_inter:
            writer.write_breakages(s.breakages())
        self.timing["snapshot"] += self.clock() - t0


def _write_rows(path: Path, rows: list[dict]) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w", newline="") as f:
        table = csv.DictWriter(f, fieldnames=COLUMNS)
        table.writeheader()
        table.writerows(rows)
    os.replace(tmp, path)


def _read_rows(path: Path, upto: int) -> list[dict]:
    """Rows of an existing table with ``step <= upto`` (a resumed run rewrites the rest)."""
    if not path.exists():
        return []
    with open(path, newline="") as f:
        rows = [r for r in csv.DictReader(f) if int(r["step"]) <= upto]
    return rows


def _check_layout(scene):
    """Refuse a checkpoint whose state another engine version laid out (the compiled
    kernels index it without bounds checks)."""
    problem = scene.layout_problem() if hasattr(scene, "layout_problem") else "no layout"
    if problem is not None:
        raise ValueError(f"resume: the checkpoint was written by another cdem engine "
                         f"({problem}); rerun without --resume")
