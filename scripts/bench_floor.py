"""What this machine gives for cdem's two hottest loops, compiled without Numba.

The per-update targets of the contact and cohesion benchmarks (20 ns per contact
update, 15 ns per cohesive interaction, one thread) are set against the engine's
Numba kernels. This script asks whether the gap is Numba's or the algorithm's on
this machine: it times, on the same data and in alternating runs of the same
minutes,

- the Gauss-Seidel sweep (``cdem.engine.solve.gauss_seidel``, one thread, no
  relaxation) on the first solve of the 5000-pentagon box of
  ``bench_contacts.py`` (its N = 5000 scene, 50 steps in), against the same sweep in
  C (``scripts/floor/gauss_seidel.c``: the same rows, block order and local solve),
  and against C variants that drop parts of the work: they are not solvers, they
  bound what the remaining work costs (the variants are described in the C file);
- the objective cohesion pass by mirror units (``cohesive_forces_units``, one part)
  on the 29 592-interaction network of ``bench_cohesion.py`` (50 steps in), against
  the same pass in C (``scripts/floor/cohesion.c``), and the per-step packing of the
  bodies it reads (``pack_bodies``, one sincos a body), which the cohesion benchmark
  also counts.

The C is compiled here with ``$CC`` (default ``cc``) at ``-O3 -march=native
-ffp-contract=fast`` (Numba's kernels use ``fastmath={"contract"}``) and loaded with
ctypes. The script checks that the C sweep and pass give the Numba kernels' numbers
(to rounding) before it times them, so the comparison is of the same computation.

Usage: python scripts/bench_floor.py [--repeat 7] [--sweeps 40] [-o docs/bench_floor.md]
"""

from __future__ import annotations

import argparse
import ctypes
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_cohesion as bco  # noqa: E402
import bench_contacts as bc  # noqa: E402

from cdem.engine import layout as lay  # noqa: E402
from cdem.engine.detect import detect  # noqa: E402
from cdem.engine.laws.cohesion import cohesive_forces_units, pack_bodies  # noqa: E402
from cdem.engine.solve import delassus, free_velocity, gauss_seidel, warm_start  # noqa: E402
from cdem.engine.step import predict  # noqa: E402

HERE = Path(__file__).resolve().parent / "floor"
FLAGS = ["-O3", "-march=native", "-ffp-contract=fast", "-fPIC", "-shared"]
GS_VARIANTS = {
    "C, the same sweep": [],
    "C, sticking case only (no branches)": ["-DSTICK_ONLY"],
    "C, no velocity write-back": ["-DNO_WRITEBACK"],
    "C, both of the above": ["-DSTICK_ONLY", "-DNO_WRITEBACK"],
}
D = ctypes.POINTER(ctypes.c_double)
L = ctypes.POINTER(ctypes.c_int64)


def _ptr(a):
    return a.ctypes.data_as(D if a.dtype == np.float64 else L)


def build(cc, source, defines, out_dir, name):
    path = Path(out_dir) / f"{name}.so"
    subprocess.run([cc, *FLAGS, *defines, str(HERE / source), "-o", str(path), "-lm"],
                   check=True)
    return ctypes.CDLL(str(path))


def contact_state():
    """The first Gauss-Seidel problem of the N = 5000 box after 50 steps."""
    pos, ang = bc.settled_sample(5000)
    scene, _, _ = bc.build_scene(5000, 1e-4, pos, ang)
    scene.step(50)
    a = scene.engine
    bodies, contacts, fp, ist = a.bodies, a.contacts, a.fparams, a.istate
    h = fp[lay.P_DT]
    predict(bodies.pos, bodies.ang, bodies.vel, h, fp[lay.P_THETA], a.pos_m, a.ang_m)
    detect(bodies, a.shapes, a.pairs, contacts, a.mu, a.e, fp, ist, a.pos_m, a.ang_m)
    nc = int(ist[lay.S_NCONTACTS])
    free_velocity(bodies.vel, bodies.invm, bodies.fext, a.bonds.fcoh, h)
    delassus(contacts.cf, contacts.cb, nc, bodies.invm)
    warm_start(contacts.cf, contacts.cb, nc, bodies.vel, bodies.invm)
    return {"cf": np.ascontiguousarray(contacts.cf[:nc]),
            "cb": np.ascontiguousarray(contacts.cb[:nc]),
            "vel": bodies.vel.copy(), "invm": np.ascontiguousarray(bodies.invm),
            "order": np.ascontiguousarray(contacts.c_order),
            "groups": np.ascontiguousarray(ist[lay.S_GROUPS:lay.S_GROUPS + 5])}


def cohesion_state():
    """The bonded 5000-pentagon network of bench_cohesion.py after 50 steps."""
    scene, _, _ = bco.bonded_sample(5000)
    scene.step(50)
    a = scene.engine
    bonds = a.bonds
    pack_bodies(a.pos_m, a.ang_m, a.bodies.vel, bonds.bpk)
    return {"bpk": bonds.bpk.copy(), "bb": np.ascontiguousarray(bonds.bb),
            "bp": bonds.unit_rows.copy(), "units": np.ascontiguousarray(bonds.units),
            "b_state": np.ascontiguousarray(bonds.b_state, dtype=np.int64),
            "pos_m": a.pos_m.copy(), "ang_m": a.ang_m.copy(), "vel": a.bodies.vel.copy()}


def time_contacts(libs, s, repeat, sweeps):
    nc = s["cf"].shape[0]

    def numba_run():
        cf, v = s["cf"].copy(), s["vel"].copy()
        t = time.perf_counter()
        gauss_seidel(cf, s["cb"], nc, s["order"], s["groups"], v, s["invm"], 0.0, sweeps,
                     1.0)
        return time.perf_counter() - t, v

    def c_run(lib):
        cf, v = s["cf"].copy(), s["vel"].copy()
        t = time.perf_counter()
        lib.gauss_seidel(_ptr(cf), _ptr(s["cb"]), nc, _ptr(s["order"]), _ptr(s["groups"]),
                         _ptr(v), _ptr(s["invm"]), sweeps)
        return time.perf_counter() - t, v

    _, v_ref = numba_run()  # compiles
    _, v_c = c_run(libs["C, the same sweep"])
    err = float(np.abs(v_c - v_ref).max() / np.abs(v_ref).max())
    if not err < 1e-12:
        raise SystemExit(f"the C sweep does not give the Numba sweep's velocities ({err:.1e})")
    times = {"Numba (cdem)": []} | {k: [] for k in libs}
    for _ in range(repeat):
        times["Numba (cdem)"].append(numba_run()[0])
        for k, lib in libs.items():
            times[k].append(c_run(lib)[0])
    return {k: np.array(v) / (nc * sweeps) * 1e9 for k, v in times.items()}, nc, err


def time_cohesion(lib, s, repeat, calls=20):
    bpk, bb, bp, units, b_state = s["bpk"], s["bb"], s["bp"], s["units"], s["b_state"]
    n_bodies, n_units = bpk.shape[0], units.shape[0]
    n_int = int(units[:, 1].sum())
    acc = np.zeros((1, n_bodies, 3))
    bout = np.zeros((bb.shape[0], 8))
    b_event = np.zeros((bb.shape[0], 3))
    state = b_state.copy()
    acc_c = np.zeros((n_bodies, 3))
    bpk2 = bpk.copy()

    def numba_run():
        t = time.perf_counter()
        for _ in range(calls):
            cohesive_forces_units(bpk, bb, bp, units, state, bout, acc, 1.0, 0, b_event)
        return (time.perf_counter() - t) / calls

    def c_run():
        t = time.perf_counter()
        for _ in range(calls):
            lib.cohesion_units(_ptr(bpk), _ptr(bb), _ptr(bp), _ptr(units), n_units,
                               _ptr(b_state), _ptr(acc_c), n_bodies, 1.0)
        return (time.perf_counter() - t) / calls

    def pack_run():
        t = time.perf_counter()
        for _ in range(calls):
            pack_bodies(s["pos_m"], s["ang_m"], s["vel"], bpk2)
        return (time.perf_counter() - t) / calls

    numba_run()
    c_run()
    pack_run()
    scale = float(np.abs(acc[0]).max())
    err = float(np.abs(acc_c - acc[0]).max() / scale)
    if not err < 1e-12:
        raise SystemExit(f"the C pass does not give the Numba pass's forces ({err:.1e})")
    times = {"Numba (cdem) units pass": [], "C, the same pass": [],
             "Numba pack_bodies (sincos a body)": []}
    for _ in range(repeat):
        times["Numba (cdem) units pass"].append(numba_run())
        times["C, the same pass"].append(c_run())
        times["Numba pack_bodies (sincos a body)"].append(pack_run())
    return {k: np.array(v) / n_int * 1e9 for k, v in times.items()}, n_int, err


def table(rows, base):
    ref = np.median(rows[base])
    out = ["| code | ns median | ns range | against Numba |", "|---|---|---|---|"]
    for k, v in rows.items():
        out.append(f"| {k} | {np.median(v):.1f} | {v.min():.1f}-{v.max():.1f} "
                   f"| {np.median(v) / ref:.2f}x |")
    return out


def reading(gs, coh):
    """The figures against the benchmarks' one-thread targets (computed)."""
    m = {k: float(np.median(v)) for k, v in (gs | coh).items()}
    c_gs, n_gs = m["C, the same sweep"], m["Numba (cdem)"]
    c_coh, pack = m["C, the same pass"], m["Numba pack_bodies (sincos a body)"]
    return [
        "Reading (computed from the tables):",
        "",
        f"- Gauss-Seidel: the C sweep takes {c_gs / n_gs:.2f}x Numba's time, "
        f"{c_gs:.1f} ns against the 20 ns target. Without the local solve's case "
        f"selection it takes {m['C, sticking case only (no branches)']:.1f} ns, without the "
        f"velocity write-back {m['C, no velocity write-back']:.1f} ns, without both "
        f"{m['C, both of the above']:.1f} ns; a Gauss-Seidel sweep needs both.",
        f"- Cohesion: the C pass takes {c_coh / m['Numba (cdem) units pass']:.2f}x Numba's "
        f"time, {c_coh:.1f} ns, and the bodies' packing {pack:.1f} ns more per interaction: "
        f"{c_coh + pack:.1f} ns against the 15 ns target for the cohesion phase.",
    ]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--sweeps", type=int, default=40)
    ap.add_argument("-o", "--out", default=None)
    args = ap.parse_args(argv)
    cc = os.environ.get("CC", "cc")
    if shutil.which(cc) is None:
        raise SystemExit(f"no C compiler ({cc}): set CC")
    numba.set_num_threads(1)
    version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout
    with tempfile.TemporaryDirectory() as tmp:
        gs_libs = {}
        for k, defines in GS_VARIANTS.items():
            lib = build(cc, "gauss_seidel.c", defines, tmp, f"gs{len(gs_libs)}")
            lib.gauss_seidel.argtypes = [D, L, ctypes.c_int64, L, L, D, D, ctypes.c_int64]
            lib.gauss_seidel.restype = ctypes.c_double
            gs_libs[k] = lib
        coh = build(cc, "cohesion.c", [], tmp, "coh")
        coh.cohesion_units.argtypes = [D, L, D, L, ctypes.c_int64, L, D, ctypes.c_int64,
                                       ctypes.c_double]
        coh.cohesion_units.restype = ctypes.c_int64
        cs = contact_state()
        gs_rows, nc, gs_err = time_contacts(gs_libs, cs, args.repeat, args.sweeps)
        hs = cohesion_state()
        coh_rows, n_int, coh_err = time_cohesion(coh, hs, args.repeat)
    lines = [
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, one thread used; compiler: "
        f"`{version.splitlines()[0] if version else cc}` at `{' '.join(FLAGS[:3])}`; "
        f"{args.repeat} alternating repeats.",
        "",
        f"**Gauss-Seidel**, ns per contact update: the N = 5000 box's first solve, {nc} rows, "
        f"{args.sweeps} sweeps a repeat (the C sweep's velocities agree with Numba's to "
        f"{gs_err:.1e} of the largest).",
        "",
        *table(gs_rows, "Numba (cdem)"),
        "",
        f"**Cohesion**, ns per cohesive interaction: {n_int} interactions, 20 passes a "
        f"repeat (the C pass's forces agree with Numba's to {coh_err:.1e} of the largest).",
        "",
        *table(coh_rows, "Numba (cdem) units pass"),
        "",
        *reading(gs_rows, coh_rows),
    ]
    print("\n".join(lines))
    if args.out:
        out = Path(args.out)
        tmp = out.with_suffix(".tmp")
        tmp.write_text(
            "# The engine's loops against C on this machine\n\nGenerated by `python "
            f"scripts/bench_floor.py {' '.join(argv if argv is not None else sys.argv[1:])}`"
            f" on {time.strftime('%Y-%m-%d %H:%M')}.\n\n" + "\n".join(lines) + "\n")
        tmp.replace(out)


if __name__ == "__main__":
    main()
