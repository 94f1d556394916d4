"""A scene's cohesive interactions, read where the engine keeps them.

:class:`BondSet` is a view on the per-interaction arrays of a
:class:`cdem.engine.layout.Bonds` (bodies ``bb``, constants ``bf``, state ``b_state``,
breakage events ``b_event``, last state ``bout``): it copies nothing, and each change
(:meth:`BondSet.with_pairs`, :meth:`BondSet.without_pairs`) returns a new set, from which
:func:`cdem.engine.arrays.bond_arrays` builds the engine's next ``Bonds`` (the one path
the scene's first build takes too). The tables of :meth:`table` and :meth:`breakages`
are what ``Scene.bonds()`` and ``Scene.breakages()`` return.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdem.engine import layout as L
from cdem.engine.arrays import bond_arrays


@dataclass(frozen=True)
class BondSet:
    """The interactions ``bb (nb, 2)`` with constants ``bf (nb, N_BOND_FIELDS)``, states
    ``state (nb,)``, breakage events ``events (nb, 3)`` and last states ``out (nb,
    N_BOND_OUT)`` (arrays shared with the engine, not copies)."""

    bb: np.ndarray
    bf: np.ndarray
    state: np.ndarray
    events: np.ndarray
    out: np.ndarray

    @classmethod
    def empty(cls, dimension: int = 2) -> BondSet:
        if dimension == 3:
            return cls(np.zeros((0, 2), np.int64), np.zeros((0, L.N_BOND3_FIELDS)),
                       np.zeros(0, np.int64), np.zeros((0, 4)), np.zeros((0, L.N_BOND3_OUT)))
        return cls(np.zeros((0, 2), np.int64), np.zeros((0, L.N_BOND_FIELDS)),
                   np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, L.N_BOND_OUT)))

    @property
    def dimension(self) -> int:
        """3 for the rows of ``layout.BOND3_COLUMNS``, else 2."""
        return 3 if self.bf.shape[1] == L.N_BOND3_FIELDS else 2

    @classmethod
    def of(cls, bonds: L.Bonds) -> BondSet:
        """The view on an engine's ``Bonds``."""
        return cls(bonds.bb, bonds.bf, bonds.b_state, bonds.b_event, bonds.bout)

    def __len__(self) -> int:
        return len(self.bb)

    def arrays(self, n_bodies: int, invm: np.ndarray) -> L.Bonds:
        """The engine's ``Bonds`` of this set for ``n_bodies`` bodies of inverse masses
        ``invm`` (explicit damping: the effective inverse mass is ``invm`` itself until
        the scene chooses the treatment)."""
        return bond_arrays(self.bb, self.bf, n_bodies, invm, False, self.state,
                           self.events, self.out)

    def with_pairs(self, pairs, n_pts: int, rows, n_bodies: int, replace=False) -> BondSet:
        """This set with ``n_pts`` new interactions (``rows``, pair-major) on each of
        ``pairs (p, 2)``, alive and unstrained. A pair listed twice, or bonded already,
        raises ``ValueError`` unless ``replace``: then its interactions (intact or broken)
        go first and the later ones move down."""
        pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        new = _pair_keys(pairs, n_bodies)
        if len(np.unique(new)) != len(new):
            raise ValueError("pairs: a pair is listed twice")
        old = np.isin(_pair_keys(self.bb, n_bodies), new)
        if old.any() and not replace:
            i, j = self.bb[np.flatnonzero(old)[0]]
            raise ValueError(f"pairs: bodies {i} and {j} are bonded already ({int(old.sum())} "
                             "interactions of the pairs given); replace=True rebonds them")
        keep = ~old
        ij = np.repeat(pairs, n_pts, axis=0)
        out = np.zeros((len(ij), self.out.shape[1]))
        if self.dimension == 3:
            out[:, L.NXC3:L.NXC3 + 3] = rows[:, L.N03:L.N03 + 3]
        else:
            out[:, L.NXC], out[:, L.NYC] = rows[:, L.N0X], rows[:, L.N0Y]
        return BondSet(bb=np.vstack((self.bb[keep], ij)).astype(np.int64),
                       bf=np.vstack((self.bf[keep], rows)),
                       state=np.concatenate((self.state[keep], np.zeros(len(ij), np.int64))),
                       events=np.vstack((self.events[keep],
                                         np.full((len(ij), self.events.shape[1]), np.nan))),
                       out=np.vstack((self.out[keep], out)))

    def without_pairs(self, pairs, n_bodies: int) -> BondSet:
        """This set without the interactions (intact or broken) of ``pairs (p, 2)``; the
        later ones move down."""
        keep = ~np.isin(_pair_keys(self.bb, n_bodies), _pair_keys(pairs, n_bodies))
        return BondSet(bb=self.bb[keep], bf=self.bf[keep], state=self.state[keep],
                       events=self.events[keep], out=self.out[keep])

    def table(self):
        """DataFrame, one row per interaction (its state at the last step): ``fn``
        positive in tension; ``nx, ny`` (3D: ``nz``) the normal from ``body_i`` to
        ``body_j``; ``fx, fy`` (``fz``) the force on ``body_j``; a broken interaction has
        ``alive = False`` and zero force. In 3D ``delta_t`` and ``ft`` are magnitudes."""
        import pandas as pd

        out, ij = self.out, self.bb
        n_pts = np.zeros(len(ij), np.int64)
        if len(ij):
            same = np.concatenate(([False], np.all(ij[1:] == ij[:-1], axis=1)))
            for k in range(1, len(ij)):
                n_pts[k] = n_pts[k - 1] + 1 if same[k] else 0
        if self.dimension == 3:
            return pd.DataFrame({
                "body_i": ij[:, 0], "body_j": ij[:, 1], "point": n_pts,
                "alive": self.state == L.ALIVE,
                "delta_n": out[:, L.DELTA_N], "delta_t": out[:, L.DELTA_T],
                "fn": -out[:, L.FN], "ft": out[:, L.FT],
                "nx": out[:, L.NXC3], "ny": out[:, L.NXC3 + 1], "nz": out[:, L.NXC3 + 2],
                "fx": out[:, L.FX3], "fy": out[:, L.FX3 + 1], "fz": out[:, L.FX3 + 2],
            })
        return pd.DataFrame({
            "body_i": ij[:, 0], "body_j": ij[:, 1], "point": n_pts,
            "alive": self.state == L.ALIVE,
            "delta_n": out[:, L.DELTA_N], "delta_t": out[:, L.DELTA_T],
            "fn": -out[:, L.FN], "ft": out[:, L.FT],
            "nx": out[:, L.NXC], "ny": out[:, L.NYC],
            "fx": out[:, L.FN] * out[:, L.NXC] - out[:, L.FT] * out[:, L.NYC],
            "fy": out[:, L.FN] * out[:, L.NYC] + out[:, L.FT] * out[:, L.NXC],
        })

    def breakages(self, dt: float):
        """DataFrame of every breakage: step, time, pair, interaction, x, y, mode."""
        import pandas as pd

        broken = np.flatnonzero(self.state != L.ALIVE)
        ev = self.events[broken]
        order = np.lexsort((broken, ev[:, 0]))
        broken, ev = broken[order], ev[order]
        table = {
            "step": ev[:, 0].astype(np.int64), "time": ev[:, 0] * dt,
            "body_i": self.bb[broken, 0], "body_j": self.bb[broken, 1],
            "interaction": broken, "x": ev[:, 1], "y": ev[:, 2],
        }
        if self.dimension == 3:
            table["z"] = ev[:, 3]
        table["mode"] = np.where(self.state[broken] == L.BROKEN_TENSION, "tension", "shear")
        return pd.DataFrame(table)


def _pair_keys(ij, n_bodies):
    """One integer per row of ``ij (k, 2)``, the same for ``(i, j)`` and ``(j, i)``."""
    ij = np.asarray(ij, dtype=np.int64).reshape(-1, 2)
    return ij.min(axis=1) * n_bodies + ij.max(axis=1)
