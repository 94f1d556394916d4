"""Every layout of the engine's state: the named state groups, their columns, the
parameter and counter indices, in one place.

The compiled kernels receive the state as named tuples (``collections.namedtuple``,
which Numba compiles to plain tuples: ``bodies.pos`` costs what ``bodies[0]`` did).
Rows of 2D float arrays are read through the column constants below; their names
are kept beside them (``*_COLUMNS``) for files and DataFrames.

Units are the caller's (cdem's experiments: docs/model.md section 1).

A trap of Numba 0.68: inside a ``prange`` body, a write through a named tuple's field
(``bodies.vel[k] = ...``) is lost. Parallel kernels take plain arrays, or bind the
fields to locals before the loop, or pass the tuple on to a function they call.

State groups (``n`` bodies, ``m`` polygon vertices, ``P`` pair capacity, ``C``
contact-row capacity, ``nb`` cohesive interactions):

- :class:`Bodies`: ``pos[n, 2]`` centroids, ``ang[n]`` rotations [rad],
  ``vel[n, 3]`` (vx, vy, omega), ``invm[n, 3]`` inverse mass and polar inertia per
  degree of freedom (0 where prescribed), ``fext[n, 3]`` external force and torque,
  ``radius[n]`` disc radius or polygon circumradius, ``kind[n]`` (:data:`KIND_DISC`,
  :data:`KIND_POLYGON`), ``vstart[n]``, ``vcount[n]`` the polygon's vertex rows,
  ``material[n]``, ``is_large[n]`` kept out of the cell grid, ``is_fixed[n]`` no free
  degree of freedom, ``reaction[n, 3]`` force and torque of the last step's contacts
  and bonds; ``mass[n, 3]`` (mass, mass, polar inertia) and ``force[n, 3]`` the applied
  force and torque without gravity, which no kernel reads (the scene derives ``invm``
  and ``fext`` from them).
- :class:`Shapes`: body-frame ``verts[m, 2]`` and outward edge ``normals[m, 2]``;
  ``wverts``, ``wnormals`` the same in the world frame at the predicted configuration,
  computed when the narrow phase needs them: ``wstamp[n]`` the step they are of.
- :class:`Pairs`: the Verlet list ``pairs[P, 2]`` and its memory (reference face,
  warm-start impulses per feature, skip bound and cached narrow phase in
  ``pair_skip[P, N_SKIP_FIELDS]``), the bodies' reference configuration and
  odometers, the step's watched pairs, and the sleeping pairs' wake-up and floor
  clocks (``wake``, ``floor``) with the motion clock ``clock[N_CLOCK]``.
- :class:`Contacts`: the step's contact rows ``cf[C, N_CONTACT_FIELDS]`` (columns
  below), their bodies ``cb[C, 2]``, pair, slot and feature, and the Gauss-Seidel
  block order ``c_order``.
- :class:`Bonds`: the cohesive interactions: bodies ``bb[nb, 2]``, constants
  ``bf[nb, N_BOND_FIELDS]``, state and breakage events, each body's interactions
  (``adj_start``, ``adj``), the gathered force ``fcoh[n, 3]``, each body's own
  dashpot ``damp[n, 3]`` and the step's effective inverse mass ``invm_eff[n, 3]``,
  the packed bodies ``bpk[n, 8]``, the last state ``bout[nb, N_BOND_OUT]``, the
  per-part accumulators ``acc``, and the mirror units with their rows.
- :class:`Engine`: all of the above, the parameters (``fparams``, ``iparams``),
  the counters (``istate``) and the predicted configuration (``pos_m``, ``ang_m``).
"""

from collections import namedtuple

# --- state groups ------------------------------------------------------------------------

BODY_FIELDS = ("pos", "ang", "vel", "invm", "fext", "radius", "kind", "vstart", "vcount",
               "material", "is_large", "is_fixed", "reaction", "mass", "force")
SHAPE_FIELDS = ("verts", "normals", "wverts", "wnormals", "wstamp")
PAIR_FIELDS = ("pairs", "pair_ref", "pair_npts", "pair_feat", "pair_r", "ref_pos", "ref_ang",
               "pair_skip", "odometer", "prev_m", "watch", "watch_gap", "wake", "floor",
               "clock")
# The fields of Pairs indexed per pair (the others are per body or per run; the watch
# list is rebuilt every step): what a reallocation copies over.
PER_PAIR_FIELDS = ("pairs", "pair_ref", "pair_npts", "pair_feat", "pair_r", "pair_skip",
                   "watch", "watch_gap", "wake", "floor")
CONTACT_FIELDS = ("cf", "cb", "c_pair", "c_slot", "c_feat", "c_order")
BOND_FIELDS = ("bb", "bf", "b_state", "b_event", "adj_start", "adj", "fcoh", "damp",
               "invm_eff", "bpk", "bout", "acc", "units", "unit_rows")
ENGINE_FIELDS = ("bodies", "shapes", "pairs", "contacts", "bonds", "mu", "e", "fparams",
                 "iparams", "istate", "pos_m", "ang_m")

# mass and force default to None so that a checkpoint of a cdem before them unpickles (and
# is then refused by Scene.layout_problem).
Bodies = namedtuple("Bodies", BODY_FIELDS, defaults=(None, None))
Shapes = namedtuple("Shapes", SHAPE_FIELDS)
Pairs = namedtuple("Pairs", PAIR_FIELDS)
Contacts = namedtuple("Contacts", CONTACT_FIELDS)
Bonds = namedtuple("Bonds", BOND_FIELDS)
Engine = namedtuple("Engine", ENGINE_FIELDS)

# --- bodies ------------------------------------------------------------------------------

KIND_DISC = 0
KIND_POLYGON = 1

# --- parameters and counters -------------------------------------------------------------

# fparams: the float parameters of a run.
(P_DT, P_THETA, P_TOL, P_ALERT, P_SKIN, P_REC_RATE, P_REC_SPEED, P_WATCH,
 P_RELAX) = range(9)
N_FLOAT_PARAMS = 9
# iparams: the integer parameters. I_THREADS: the Numba threads of this call (1: the
# serial twins of the parallel kernels run), set by the caller at each call.
# I_SLEEP: grain pairs far from their row limit sleep (detect.pairs); 0 only to check
# that the rows are the same without. I_LAZY_WORLD 1: a step whose previous step made
# few narrow tests computes the world geometry of the bodies it tests only, else of
# every polygon (detect); 0 and 2 force every polygon and the tested bodies (the same
# numbers; only to check that).
(I_MAX_ITER, I_BOND_MODE, I_IMPLICIT_DAMPING, I_NARROW_SKIP, I_THREADS, I_SLEEP,
 I_LAZY_WORLD) = range(7)
N_INT_PARAMS = 7
# iparams[I_IMPLICIT_DAMPING]: 1 implicit, 0 explicit (or no bonds); DAMPING_TO_CHOOSE
# after the bonds are built, until the scene chooses (before the next step).
DAMPING_TO_CHOOSE = -1
# istate: the counters and the step's bookkeeping. S_GROUPS .. S_GROUPS + 5: the step's
# row groups for Gauss-Seidel (r1, r2, and the blocks of each group, see
# solve.group_block_order); S_PAIR1, S_PAIR2: the pair groups (detect.pairs.group_pairs);
# S_BONDS_BUILT: the step at which the Bonds were built (the cohesion pass's input,
# bonds.bpk, holds a step once S_STEP is past it).
(S_NPAIRS, S_NCONTACTS, S_RNG, S_STEP, S_REBUILDS, S_NEEDED, S_BROKEN, S_DAMP_DIRTY,
 S_NARROW_TESTS, S_NWATCH, S_WATCH_ROWS, S_GROUPS, _S_G1, _S_G2, _S_G3, _S_G4, S_PAIR1,
 S_PAIR2, S_BONDS_BUILT) = range(19)
N_INT_STATE = 19

# Per-step statistics (Scene.step_stats).
STAT_NAMES = ("iterations", "change", "residual", "rows", "active", "pairs", "rebuilt",
              "broken")
(ST_ITER, ST_CHANGE, ST_RESIDUAL, ST_ROWS, ST_ACTIVE, ST_PAIRS, ST_REBUILT,
 ST_BROKEN) = range(len(STAT_NAMES))
N_STATS = len(STAT_NAMES)

# run_chunk status codes.
STATUS_OK = 0
STATUS_PAIR_OVERFLOW = 1
STATUS_NONFINITE = 2

# --- pairs -------------------------------------------------------------------------------

# pair_skip columns: the skip bound's (separation, travel, rotation), then what the last
# full polygon-polygon call left for the cached one (its largest separation, the
# incident-edge margin, the summed odometers then, and its incident edge: -1 none).
(SKIP_SEP, SKIP_TRAVEL, SKIP_TURN, FULL_MAX_SEP, FULL_MARGIN, FULL_TRAVEL, FULL_TURN,
 FULL_INCIDENT) = range(8)
N_SKIP_FIELDS = 8

# Sleeping pairs (detect.pairs): clock columns. CLOCK: the motion clock, the sum over
# steps of the largest reach any grain's motion adds in a step (travel plus rotation
# times LEVER); LEVER: the largest rotation lever of a pair of grains; SPEED: the step's
# bound on any grain pair's closing speed (solve.settle_watch); FLOOR: the least floor
# of the pairs asleep in the step; TESTS: the narrow tests of the last step (detect's
# choice of world geometry).
(CLOCK, CLOCK_LEVER, CLOCK_SPEED, CLOCK_FLOOR, CLOCK_TESTS) = range(5)
N_CLOCK = 5

# --- contact rows ------------------------------------------------------------------------

# The 16 columns every sweep reads come first (two cache lines of a 64-byte aligned
# row); the sliding branch's extra data and the output geometry follow.
CONTACT_COLUMNS = ("nx", "ny", "rin", "rit", "rjn", "rjt", "wnn", "wnt", "mu", "target", "rn",
                   "rt", "iwnn", "i11", "i12", "i22", "wtt", "isp", "ism", "gap", "px", "py")
(NX, NY, RIN, RIT, RJN, RJT, WNN, WNT, MU, TARGET, RN, RT, IWNN, I11, I12, I22,
 WTT, ISP, ISM, GAP, PX, PY) = range(len(CONTACT_COLUMNS))
N_CONTACT_FIELDS = 24  # padded to three cache lines

# --- cohesive interactions ---------------------------------------------------------------

# bf columns: the points' body-frame offsets, the bonding normal, the rest length, the
# stiffnesses and dashpots, the breakage thresholds, and cos and sin of the mean bonding
# angle (theta_i0 + theta_j0) / 2 (all the objective form needs of the bonding angles).
# 15 columns: 120 bytes a row, streamed once per step.
BOND_COLUMNS = ("aix", "aiy", "ajx", "ajy", "n0x", "n0y", "l0", "kn", "kt", "cn", "ct",
                "dn_max", "dt_max", "cb0", "sb0")
(AIX, AIY, AJX, AJY, N0X, N0Y, L0, KN, KT, CN, CT, DN_MAX, DT_MAX, CB0,
 SB0) = range(len(BOND_COLUMNS))
N_BOND_FIELDS = len(BOND_COLUMNS)
# bout columns: an interaction's last state (Delta, force, normal); 8 wide.
BOND_OUT_COLUMNS = ("delta_n", "delta_t", "fn", "ft", "nx", "ny")
(DELTA_N, DELTA_T, FN, FT, NXC, NYC) = range(len(BOND_OUT_COLUMNS))
N_BOND_OUT = 8
# b_event columns: the step of the breakage and the interaction's midpoint then.
(EV_STEP, EV_X, EV_Y) = range(3)
# b_state values.
ALIVE = 0
BROKEN_TENSION = 1
BROKEN_SHEAR = 2
# iparams[I_BOND_MODE]: the relative displacement (docs/model.md section 5.4).
MODE_OBJECTIVE = 0
MODE_PAPER = 1
# bpk columns: the bodies packed for the cohesion pass (one cache line a body).
(BPK_X, BPK_Y, BPK_CH, BPK_SH, BPK_VX, BPK_VY, BPK_W) = range(7)
N_BPK = 8
# The interactions are summed in this many fixed parts (one per thread at most), so that
# the forces are the same, bit for bit, whatever the number of threads.
COHESION_PARTS = 2

# =========================================================================================
# Three dimensions (cdem.scene3d.Scene3D; the kernels of step3d, solve3d, detect/*3d,
# laws/contact3d, rigid3d). The parameters (fparams, iparams), the counters (istate), the
# statistics and the status codes above are shared with 2D; only the state groups differ
# where the geometry does.
#
# State groups (``n`` bodies, ``m`` polyhedron vertices, ``f`` faces, ``k`` face-vertex
# entries, ``e`` edges, ``P`` pair capacity, ``C`` row capacity):
#
# - :class:`Bodies3D`: ``pos[n, 3]`` centroids, ``quat[n, 4]`` unit quaternions (w, x, y,
#   z) of the principal frame, ``vel[n, 6]`` (v, omega) with omega in the world frame,
#   ``invm[n]`` inverse mass, ``iinv[n, 3]`` principal inverse inertia, ``inertia[n, 3]``
#   principal inertia (0 and 0 where driven), ``iw[n, 6]`` the world inverse inertia at
#   q_m (xx, yy, zz, xy, xz, yz; :data:`SYM3`), ``fext[n, 6]`` external force and torque,
#   ``radius[n]`` sphere radius or bounding radius (0 for a plane), ``kind[n]``
#   (:data:`KIND_SPHERE`, :data:`KIND_POLYHEDRON`, :data:`KIND_PLANE`), the polyhedron's
#   vertex, face and edge rows (``vstart, vcount, fstart, fcount, estart, ecount``),
#   ``material[n]``, ``is_large[n]`` kept out of the cell grid, ``is_fixed[n]`` no free
#   degree of freedom, ``reaction[n, 6]`` force and torque (about the centroid) of the last
#   step's contacts.
# - :class:`Shapes3D`: body-frame ``verts[m, 3]``; faces: ``face_vstart[f]``,
#   ``face_vcount[f]`` into ``face_verts[k]`` (vertex rows, counter-clockwise seen from
#   outside), outward unit ``fnormals[f, 3]``; ``edges[e, 2]`` (vertex rows) and
#   ``edge_faces[e, 2]`` (the two faces along it); ``wverts``, ``wfnormals`` the same in
#   the world frame at q_m. A plane's normal is its body-frame +z (its quaternion).
# - :class:`Pairs3D`: the Verlet list ``pairs[P, 2]``, the reference feature
#   ``pair_ref[P]`` (hysteresis), the warm start per point feature (``pair_npts``,
#   ``pair_feat[P, MAX_PATCH]``, world impulse ``pair_r[P, MAX_PATCH, 3]``), the
#   configuration of the last rebuild (``ref_pos``, ``ref_quat``).
# - :class:`Contacts3D`: the rows ``cf[C, N_CONTACT3_FIELDS]`` (:data:`CONTACT3_COLUMNS`),
#   their bodies ``cb[C, 2]``, pair, slot and feature, and the block order ``c_order``.
# - :class:`Bonds3D`: the cohesive interactions (three a bonded pair): bodies ``bb[nb, 2]``,
#   constants ``bf[nb, N_BOND3_FIELDS]`` (:data:`BOND3_COLUMNS`), state ``b_state[nb]`` and
#   breakage events ``b_event[nb, 4]`` (step, x, y, z), the gathered force and torque
#   ``fcoh[n, 6]`` (``(0, 6)`` in a scene without bonds: nothing to add), the last state
#   ``bout[nb, N_BOND3_OUT]``, the per-part accumulators ``acc[COHESION_PARTS, n, 6]`` and
#   ``bvel[n, 6]``, the velocities v_n the step's pass read (its state is recomputed from
#   them, ``pos_m`` and ``quat_m`` on demand); with implicit damping each body's own
#   dashpot ``damp[n, 2]`` (translation, rotation: isotropic bounds) and the step's
#   effective inverse mass ``invm_eff[n]`` and principal inverse inertia ``iinv_eff[n, 3]``
#   (``1 / (m + h D)``, ``1 / (I_k + h D_rot)``); with explicit damping these two are the
#   bodies' own ``invm`` and ``iinv`` (the same arrays) and ``damp`` is ``(0, 2)``.
# - :class:`Engine3D`: the groups, the material tables, the parameters and counters, and
#   the predicted configuration (``pos_m``, ``quat_m``).

BODY3_FIELDS = ("pos", "quat", "vel", "invm", "iinv", "inertia", "iw", "fext", "radius",
                "kind", "vstart", "vcount", "fstart", "fcount", "estart", "ecount",
                "material", "is_large", "is_fixed", "reaction")
SHAPE3_FIELDS = ("verts", "face_vstart", "face_vcount", "face_verts", "fnormals", "edges",
                 "edge_faces", "wverts", "wfnormals")
PAIR3_FIELDS = ("pairs", "pair_ref", "pair_npts", "pair_feat", "pair_r", "ref_pos",
                "ref_quat")
PER_PAIR3_FIELDS = ("pairs", "pair_ref", "pair_npts", "pair_feat", "pair_r")
BOND3_FIELDS = ("bb", "bf", "b_state", "b_event", "fcoh", "bout", "acc", "bvel", "damp",
                "invm_eff", "iinv_eff")
ENGINE3_FIELDS = ("bodies", "shapes", "pairs", "contacts", "bonds", "mu", "e", "fparams",
                  "iparams", "istate", "pos_m", "quat_m")

Bodies3D = namedtuple("Bodies3D", BODY3_FIELDS)
Shapes3D = namedtuple("Shapes3D", SHAPE3_FIELDS)
Pairs3D = namedtuple("Pairs3D", PAIR3_FIELDS)
Contacts3D = namedtuple("Contacts3D", CONTACT_FIELDS)  # the same fields as in 2D
Bonds3D = namedtuple("Bonds3D", BOND3_FIELDS)
Engine3D = namedtuple("Engine3D", ENGINE3_FIELDS)

KIND_SPHERE = 0
KIND_POLYHEDRON = 1
KIND_PLANE = 2

# The contact points a pair can give (a face-face patch is reduced to this many).
MAX_PATCH = 4

# iw columns: a symmetric 3x3 matrix (also the W and W^-1 blocks of the rows).
SYM3 = ("xx", "yy", "zz", "xy", "xz", "yz")
(SXX, SYY, SZZ, SXY, SXZ, SYZ) = range(6)


def _columns3():
    names = []
    for vec in ("n", "t1", "t2"):  # the contact frame: normal i -> j, two tangents
        names += [f"{vec}{c}" for c in "xyz"]
    # r x e for each axis e of the frame, bodies i and j; then the same times the body's
    # world inverse inertia (the angular velocity a unit impulse along e gives).
    for arm in ("ci", "cj", "ki", "kj"):
        names += [f"{arm}{e}{c}" for e in ("n", "1", "2") for c in "xyz"]
    names += [f"w{a}" for a in ("nn", "11", "22", "n1", "n2", "12")]    # W (SYM3 order)
    names += [f"wi{a}" for a in ("nn", "11", "22", "n1", "n2", "12")]   # W^-1
    names += ["mu", "target", "rn", "r1", "r2", "gap", "px", "py", "pz", "iwnn"]
    return tuple(names)


# Contact rows in 3D. Blocks of columns: N3, T13, T23 (3 each), CI3, CJ3, KI3, KJ3 (9 each:
# the n, t1, t2 vectors in turn), W3, WI3 (6 each, in the order nn, 11, 22, n1, n2, 12).
CONTACT3_COLUMNS = _columns3()
N3, T13, T23 = 0, 3, 6
CI3, CJ3, KI3, KJ3 = 9, 18, 27, 36
W3, WI3 = 45, 51
(MU3, TARGET3, RN3, R13, R23, GAP3, PX3, PY3, PZ3,
 IWNN3) = range(57, 57 + 10)
N_CONTACT3_FIELDS = 72  # padded to nine cache lines
assert len(CONTACT3_COLUMNS) == IWNN3 + 1 <= N_CONTACT3_FIELDS

# Cohesive interactions in 3D (laws.cohesion, the 3D pass). The scalar constants sit in the
# columns of the same names as in 2D (L0, KN, KT, CN, CT, DN_MAX, DT_MAX: 6 .. 12), so
# interaction_constants, breaks and the thresholds read one layout. Vectors: the points'
# offsets in the principal frames of body i (A3I ..+3) and of body j (A3J ..+3), the world
# normal at bonding N03 (..+3), and the conjugates of the two bodies' principal-frame
# quaternions at bonding, QI0 and QJ0 (w, x, y, z; ..+4): the objective form's mean
# rotation since bonding (docs/model.md section 11). 24 columns: three cache lines a row.
BOND3_COLUMNS = ("aix", "aiy", "aiz", "ajx", "ajy", "ajz", "l0", "kn", "kt", "cn", "ct",
                 "dn_max", "dt_max", "n0x", "n0y", "n0z", "qi0w", "qi0x", "qi0y", "qi0z",
                 "qj0w", "qj0x", "qj0y", "qj0z")
A3I, A3J, N03, QI0, QJ0 = 0, 3, 13, 16, 20
N_BOND3_FIELDS = len(BOND3_COLUMNS)
assert (BOND3_COLUMNS[L0], BOND3_COLUMNS[KN], BOND3_COLUMNS[DT_MAX]) == ("l0", "kn", "dt_max")
# bout columns in 3D: delta_n, |delta_t|, fn, |ft| (as 2D's first four), the current normal,
# and the force on j (world).
BOND3_OUT_COLUMNS = ("delta_n", "delta_t", "fn", "ft", "nx", "ny", "nz", "fx", "fy", "fz")
(NXC3, FX3) = (4, 7)
N_BOND3_OUT = len(BOND3_OUT_COLUMNS)
EV_Z = 3
# Interactions per bonded pair in 3D (docs/model.md section 11).
N_PTS3 = 3
