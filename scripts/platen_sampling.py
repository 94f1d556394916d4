"""The platens' mismatch of single steps against means over intervals (docs/packing.md).

Runs the benchmark compression on a sample step by step from ``--first`` to ``--last``
(after stepping to ``--first`` in one call), records the reactions of both platens
at every step, checks that the steps the rows sample give the rows of a finished run's
``stress_strain.csv`` (``--table``, bit for bit), and prints the largest mismatch, in %
of that run's peak, of single steps and of means over 10 to 500 steps.

    python scripts/platen_sampling.py --sample SAMPLE --table RUN/stress_strain.csv
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from cdem.io.sample import read_sample
from cdem.prep.sample import scene_from_sample
from cdem.spec import load_spec

CONFIG = Path(__file__).resolve().parent.parent / "configs" / "paper" / "benchmark.yaml"
WINDOWS = (10, 50, 100, 200, 500)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sample", type=Path, required=True)
    ap.add_argument("--table", type=Path, required=True,
                    help="stress_strain.csv of the benchmark run on the same sample")
    ap.add_argument("--first", type=int, default=20000)
    ap.add_argument("--last", type=int, default=110000)
    args = ap.parse_args()
    spec = load_spec(CONFIG)
    sample = read_sample(args.sample)
    scene, bottom, top = scene_from_sample(sample, spec)
    scene.set_velocity(top, (0.0, -spec.compression.velocity))
    w0 = sample.box[2] - sample.box[0]
    scene.step(args.first)
    rows = []
    while scene.n_steps < args.last:
        scene.step(1)
        rows.append((scene.n_steps, scene.reaction(top)[1] / w0,
                     -scene.reaction(bottom)[1] / w0))
    r = np.array(rows)
    step, s_top, s_bot = r[:, 0].astype(int), r[:, 1], r[:, 2]
    ref = pd.read_csv(args.table).set_index("step")
    peak = ref.stress_top.max()
    sampled = step % 100 == 0
    same = np.array_equal(s_top[sampled], ref.stress_top.loc[step[sampled]].to_numpy())
    print(f"steps {args.first}-{args.last}; rows reproduced bit for bit: {same}")
    mis = np.abs(s_top - s_bot) / peak
    print(f"largest mismatch, single steps: {100 * mis.max():.2f} % of the peak "
          f"(step {step[np.argmax(mis)]}); the rows' steps: {100 * mis[sampled].max():.2f} %")
    for w in WINDOWS:
        n = len(s_top) // w * w
        m = np.abs(s_top[:n].reshape(-1, w).mean(1) - s_bot[:n].reshape(-1, w).mean(1))
        print(f"means over {w} steps: {100 * m.max() / peak:.2f} %, "
              f"{int((m / peak > 0.02).sum())} of {len(m)} over 2 %")


if __name__ == "__main__":
    main()
