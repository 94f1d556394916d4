"""The seeded order of the Gauss-Seidel sweeps: blocks of rows, shuffled on two levels,
in the three row groups of the parallel solve (``detect.pairs.group_pairs``).

Gauss-Seidel visits the rows in blocks of :data:`GS_BLOCK` consecutive rows, the
blocks in a seeded random order: random enough to avoid a sweep-direction bias, local
enough that the bodies of a block stay in cache. The random numbers come from a 64-bit
LCG kept in ``istate[S_RNG]`` (``solver.seed``), so a run is reproducible and its
order survives a checkpoint.
"""

import numpy as np
from numba import njit

from cdem.engine.layout import S_GROUPS, S_RNG

GS_BLOCK = 16
# Blocks are shuffled within super-blocks of this many blocks (about 200 kB of rows).
GS_SUPERBLOCK = 64


@njit(cache=True)
def rng_next(state):
    """Next 31 random bits of a 64-bit LCG kept in ``state[S_RNG]``."""
    x = state[S_RNG] * 6364136223846793005 + 1442695040888963407  # wraps modulo 2^64
    state[S_RNG] = x
    return (x >> 33) & 0x7FFFFFFF


@njit(cache=True)
def _shuffle(order, first, count, state):
    for b in range(count - 1, 0, -1):
        m = rng_next(state) % (b + 1)
        tmp = order[first + b]
        order[first + b] = order[first + m]
        order[first + m] = tmp


@njit(cache=True)
def block_order(order, n_blocks, state):
    """Seeded order of ``n_blocks`` row blocks, shuffled on two levels: within
    consecutive super-blocks of ``GS_SUPERBLOCK``, and the super-blocks among
    themselves, so the random jumps of a sweep stay within a cache-sized stretch of
    rows most of the time."""
    n_super = (n_blocks + GS_SUPERBLOCK - 1) // GS_SUPERBLOCK
    supers = np.arange(n_super)
    _shuffle(supers, 0, n_super, state)
    pos = 0
    for a in range(n_super):
        first = supers[a] * GS_SUPERBLOCK
        count = min(GS_SUPERBLOCK, n_blocks - first)
        for b in range(count):
            order[pos + b] = first + b
        _shuffle(order, pos, count, state)
        pos += count


@njit(cache=True)
def group_block_order(block_start, r1, r2, nc, state):
    """Seeded order of the three row groups ``0 .. r1``, ``r1 .. r2`` and ``r2 .. nc``:
    each group's blocks of ``GS_BLOCK`` rows in :func:`block_order`'s order, as their
    first rows, group after group in ``block_start``; the group bounds and block counts
    in ``state[S_GROUPS:S_GROUPS + 5]`` (the ``groups`` of ``solve.gauss_seidel``)."""
    pos = 0
    lo = 0
    for g in range(3):
        hi = r1 if g == 0 else (r2 if g == 1 else nc)
        nb = (hi - lo + GS_BLOCK - 1) // GS_BLOCK
        block_order(block_start[pos:], nb, state)
        for b in range(pos, pos + nb):
            block_start[b] = lo + block_start[b] * GS_BLOCK
        state[S_GROUPS + 2 + g] = nb
        pos += nb
        lo = hi
    state[S_GROUPS] = r1
    state[S_GROUPS + 1] = r2
