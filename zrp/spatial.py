"""Scalar 3-vector kernels shared by the dynamics recursions.

Each function works on scalars (and 9-tuples or length-9 arrays for rotation matrices, row
major) so that the recursions in :mod:`zrp.inverse_dynamics` and :mod:`zrp.direct_dynamics`
stay plain component-wise arithmetic: numba compiles and inlines them, and
:mod:`zrp.opcount` can run the same source on counting numbers.

The rotation matrix of a joint is R(theta, u) of eq 1b; a "star" vector of link k+1 is
obtained from one of link k by R^T(theta_k, u_0k) (eqs 17, 40-44), and back by R (eqs 27, 28).
"""

from __future__ import annotations

from ._jit import kernel


@kernel
def rotation(s, c, ux, uy, uz):
    """R(theta, u) = I + [u] sin(theta) + [u]^2 (1 - cos(theta))  (eq 1b), row major.

    With |u| = 1, [u]^2 = u u^T - I, so R = cos(theta) I + sin(theta) [u] + (1 - cos) u u^T:
    12 multiplications and 10 additions.

    Args:
        s, c: sin(theta) and cos(theta).
        ux, uy, uz: the unit axis u.

    Returns:
        (R00, R01, R02, R10, R11, R12, R20, R21, R22).
    """
    v = 1.0 - c
    vx = v * ux
    vy = v * uy
    vz = v * uz
    sx = s * ux
    sy = s * uy
    sz = s * uz
    vxy = vx * uy
    vxz = vx * uz
    vyz = vy * uz
    return (c + vx * ux, vxy - sz, vxz + sy,
            vxy + sz, c + vy * uy, vyz - sx,
            vxz - sy, vyz + sx, c + vz * uz)


@kernel
def rotate(R, x, y, z):
    """R v for a row-major rotation ``R`` (9-tuple or length-9 array): 9m + 6a."""
    return (R[0] * x + R[1] * y + R[2] * z,
            R[3] * x + R[4] * y + R[5] * z,
            R[6] * x + R[7] * y + R[8] * z)


@kernel
def rotate_t(R, x, y, z):
    """R^T v for a row-major rotation ``R`` (9-tuple or length-9 array): 9m + 6a."""
    return (R[0] * x + R[3] * y + R[6] * z,
            R[1] * x + R[4] * y + R[7] * z,
            R[2] * x + R[5] * y + R[8] * z)


@kernel
def cross(ax, ay, az, bx, by, bz):
    """a x b: 6m + 3a."""
    return (ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx)


@kernel
def dot(ax, ay, az, bx, by, bz):
    """a . b: 3m + 2a."""
    return ax * bx + ay * by + az * bz


@kernel
def compose(A, B):
    """A B for row-major 3x3 matrices (9-tuples or length-9 arrays): 27m + 18a."""
    return (A[0] * B[0] + A[1] * B[3] + A[2] * B[6],
            A[0] * B[1] + A[1] * B[4] + A[2] * B[7],
            A[0] * B[2] + A[1] * B[5] + A[2] * B[8],
            A[3] * B[0] + A[4] * B[3] + A[5] * B[6],
            A[3] * B[1] + A[4] * B[4] + A[5] * B[7],
            A[3] * B[2] + A[4] * B[5] + A[5] * B[8],
            A[6] * B[0] + A[7] * B[3] + A[8] * B[6],
            A[6] * B[1] + A[7] * B[4] + A[8] * B[7],
            A[6] * B[2] + A[7] * B[5] + A[8] * B[8])
