"""Materials: names, and friction and restitution per pair of materials (symmetric,
default 0), as the scenes' tables ``mu[a, b]``, ``e[a, b]``.

Used by :class:`cdem.scene3d.Scene3D`; the same rules as :class:`cdem.scene.Scene`'s.
"""

from __future__ import annotations

import numpy as np

from cdem.args import finite_scalar


class MaterialTable:
    """Material names and the friction and restitution of their pairs."""

    def __init__(self):
        self.ids: dict[str, int] = {}
        self.friction: dict[tuple[int, int], float] = {}
        self.restitution: dict[tuple[int, int], float] = {}

    def id(self, name, create=True) -> int:
        if not isinstance(name, str) or not name:
            raise ValueError(f"material: expected a non-empty name (got {name!r})")
        if name not in self.ids:
            if not create:
                raise ValueError(f"material: unknown material {name!r} "
                                 f"(known: {sorted(self.ids)})")
            self.ids[name] = len(self.ids)
        return self.ids[name]

    def _pair(self, a, b, create=True):
        a, b = self.id(a, create), self.id(b, create)
        return min(a, b), max(a, b)

    def set_friction(self, a, b, mu):
        mu = finite_scalar("mu", mu)
        if mu < 0.0:
            raise ValueError(f"mu: friction must be >= 0 (got {mu!r})")
        self.friction[self._pair(a, b)] = mu

    def set_restitution(self, a, b, e):
        e = finite_scalar("e", e)
        if not 0.0 <= e <= 1.0:
            raise ValueError(f"e: restitution must be in [0, 1] (got {e!r})")
        self.restitution[self._pair(a, b)] = e

    def get_friction(self, a, b) -> float:
        return self.friction.get(self._pair(a, b, False), 0.0)

    def get_restitution(self, a, b) -> float:
        return self.restitution.get(self._pair(a, b, False), 0.0)

    def tables(self):
        """``(mu, e)``: square arrays over the material ids."""
        nm = max(len(self.ids), 1)
        mu = np.zeros((nm, nm))
        e = np.zeros((nm, nm))
        for (a, b), val in self.friction.items():
            mu[a, b] = mu[b, a] = val
        for (a, b), val in self.restitution.items():
            e[a, b] = e[b, a] = val
        return mu, e
