"""Rigid-body motion in 3D: unit quaternions, the world inertia, and the prediction and
update of the Moreau-Jean step (``docs/engine.md``, "Three dimensions").

Orientation: the unit quaternion ``q = (w, x, y, z)`` of the body's principal frame
(body-frame vector ``b`` -> world ``R(q) b``). Angular velocity ``omega``: world frame.
A step of rotation by ``omega`` over ``dt`` is integrated exactly, as the rotation of
angle ``|omega| dt`` about ``omega`` applied on the left, ``q' = exp(omega dt / 2) q``,
then renormalised (the product rounds ``|q|`` by a few ulps a step).

The gyroscopic term: the free motion conserves the world angular momentum
``L = I(q) omega`` with ``I(q) = R diag(I_body) R^T``; the free velocity of a step is
``omega_free = I(q_m)^-1 (I(q_n) omega_n + h torque)`` (:func:`free_velocity3`), so
``omega x I omega`` is not written: it is the change of the rotated inertia from ``q_n``
to ``q_m``, and a torque-free body keeps ``L`` to round-off.
"""

import numpy as np
from numba import njit

from cdem.engine.layout import SXX, SXY, SXZ, SYY, SYZ, SZZ
from cdem.engine.twins import njit_twin


@njit(cache=True, inline="always")
def quat_matrix(w, x, y, z):
    """The rotation matrix of the unit quaternion (w, x, y, z), as 9 scalars row by row."""
    return (1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y),
            2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x),
            2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y))


@njit(cache=True, inline="always")
def rotate_quat(w, x, y, z, ox, oy, oz, dt):
    """``exp(omega dt / 2) q``: ``q`` turned by the world rotation of angle ``|omega| dt``
    about ``omega``, renormalised."""
    wn = np.sqrt(ox * ox + oy * oy + oz * oz)
    half = 0.5 * wn * dt
    c = np.cos(half)
    # sin(half) / |omega| without the division at small angles (series to half^4).
    if half > 1e-4:
        s = np.sin(half) / wn
    else:
        s = 0.5 * dt * (1.0 - half * half / 6.0)
    aw = c
    ax = s * ox
    ay = s * oy
    az = s * oz
    rw = aw * w - ax * x - ay * y - az * z
    rx = aw * x + ax * w + ay * z - az * y
    ry = aw * y - ax * z + ay * w + az * x
    rz = aw * z + ax * y - ay * x + az * w
    norm = np.sqrt(rw * rw + rx * rx + ry * ry + rz * rz)
    return rw / norm, rx / norm, ry / norm, rz / norm


@njit(cache=True, inline="always")
def rotated_diagonal(quat, b, d0, d1, d2):
    """``R diag(d) R^T`` of body ``b``'s quaternion, as (xx, yy, zz, xy, xz, yz)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = quat_matrix(quat[b, 0], quat[b, 1],
                                                              quat[b, 2], quat[b, 3])
    return (d0 * r00 * r00 + d1 * r01 * r01 + d2 * r02 * r02,
            d0 * r10 * r10 + d1 * r11 * r11 + d2 * r12 * r12,
            d0 * r20 * r20 + d1 * r21 * r21 + d2 * r22 * r22,
            d0 * r00 * r10 + d1 * r01 * r11 + d2 * r02 * r12,
            d0 * r00 * r20 + d1 * r01 * r21 + d2 * r02 * r22,
            d0 * r10 * r20 + d1 * r11 * r21 + d2 * r12 * r22)


@njit(cache=True, inline="always")
def sym_apply(s, b, x, y, z):
    """The symmetric matrix ``s[b]`` (:data:`layout.SYM3` order) times (x, y, z)."""
    return (s[b, SXX] * x + s[b, SXY] * y + s[b, SXZ] * z,
            s[b, SXY] * x + s[b, SYY] * y + s[b, SYZ] * z,
            s[b, SXZ] * x + s[b, SYZ] * y + s[b, SZZ] * z)


@njit(cache=True)
def predict3(pos, quat, vel, h, theta, pos_m, quat_m):
    """``q_m = q_n + (1 - theta) h v_n``, the rotation integrated exactly."""
    c = (1.0 - theta) * h
    for b in range(pos.shape[0]):
        for d in range(3):
            pos_m[b, d] = pos[b, d] + c * vel[b, d]
        (quat_m[b, 0], quat_m[b, 1], quat_m[b, 2],
         quat_m[b, 3]) = rotate_quat(quat[b, 0], quat[b, 1], quat[b, 2], quat[b, 3],
                                     vel[b, 3], vel[b, 4], vel[b, 5], c)


@njit(cache=True)
def world_inverse_inertia(quat_m, iinv, iw):
    """``iw[b] = R(q_m) diag(iinv[b]) R(q_m)^T``: the step's world inverse inertia."""
    for b in range(quat_m.shape[0]):
        (iw[b, 0], iw[b, 1], iw[b, 2], iw[b, 3], iw[b, 4],
         iw[b, 5]) = rotated_diagonal(quat_m, b, iinv[b, 0], iinv[b, 1], iinv[b, 2])


def _make_free_velocity3(parallel):
    from numba import prange

    @njit_twin(parallel)
    def free_velocity3(vel, quat, invm, inertia, iw, fext, fcoh, damp, h):
        """``v_free = v_n + h f / m``; ``omega_free = I(q_m)^-1 (I(q_n) omega_n + h
        torque)`` (the module docstring), ``iw`` being ``I(q_m)^-1``, ``f`` and the torque
        the external ones ``fext`` plus the cohesive ones ``fcoh`` (``(0, 6)``: no bonds,
        nothing added). With implicit own-body damping (``damp[n, 2]``, else ``(0, 2)``)
        ``invm`` and ``iw`` are the effective ones, ``1 / (m + h D)`` and ``(I(q_m) + h
        D_rot)^-1``, and the angular momentum gains ``h D_rot omega_n``: the backward-Euler
        step of ``-D_rot omega`` (docs/model.md section 5.7). A body with no inverse inertia
        (driven) keeps its angular velocity."""
        bonded = fcoh.shape[0] > 0
        implicit = damp.shape[0] > 0
        for b in prange(vel.shape[0]):
            for d in range(3):
                f = fext[b, d] + fcoh[b, d] if bonded else fext[b, d]
                vel[b, d] += h * invm[b] * f
            tx = fext[b, 3] + fcoh[b, 3] if bonded else fext[b, 3]
            ty = fext[b, 4] + fcoh[b, 4] if bonded else fext[b, 4]
            tz = fext[b, 5] + fcoh[b, 5] if bonded else fext[b, 5]
            if iw[b, 0] + iw[b, 1] + iw[b, 2] > 0.0:
                ixx, iyy, izz, ixy, ixz, iyz = rotated_diagonal(quat, b, inertia[b, 0],
                                                                inertia[b, 1], inertia[b, 2])
                wx = vel[b, 3]
                wy = vel[b, 4]
                wz = vel[b, 5]
                own = h * damp[b, 1] if implicit else 0.0
                lx = ixx * wx + ixy * wy + ixz * wz + h * tx + own * wx
                ly = ixy * wx + iyy * wy + iyz * wz + h * ty + own * wy
                lz = ixz * wx + iyz * wy + izz * wz + h * tz + own * wz
                vel[b, 3], vel[b, 4], vel[b, 5] = sym_apply(iw, b, lx, ly, lz)
    return free_velocity3


free_velocity3 = _make_free_velocity3(False)
free_velocity3_parallel = _make_free_velocity3(True)


@njit(cache=True)
def advance3(pos, quat, vel, h, theta, pos_m, quat_m):
    """``q_{n+1} = q_m + theta h v_{n+1}``, the rotation integrated exactly."""
    c = theta * h
    for b in range(pos.shape[0]):
        for d in range(3):
            pos[b, d] = pos_m[b, d] + c * vel[b, d]
        (quat[b, 0], quat[b, 1], quat[b, 2],
         quat[b, 3]) = rotate_quat(quat_m[b, 0], quat_m[b, 1], quat_m[b, 2], quat_m[b, 3],
                                   vel[b, 3], vel[b, 4], vel[b, 5], c)


@njit(cache=True)
def rotation_angle(quat_a, quat_b, b):
    """The angle of the rotation taking body ``b``'s ``quat_a`` to its ``quat_b``."""
    dot = abs(quat_a[b, 0] * quat_b[b, 0] + quat_a[b, 1] * quat_b[b, 1]
              + quat_a[b, 2] * quat_b[b, 2] + quat_a[b, 3] * quat_b[b, 3])
    return 2.0 * np.arccos(min(dot, 1.0))
