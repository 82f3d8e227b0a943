"""Matrix exponential of a stack of small matrices, in numpy alone.

The exact discretisation of the gear model (:mod:`.dynamics`) and the jump responses of the
anti-alias filter (:mod:`.antialias`) need e^{A t} of 6-9 state matrices, 512 at a time. This
is the scaling and squaring method with the [13/13] Pade approximant of N. J. Higham, "The
scaling and squaring method for the matrix exponential revisited", SIAM J. Matrix Anal. Appl.
26(4), 2005, Algorithm 2.3, with the degree fixed at 13 (the algorithm picks 3-9 for small
norms to save products, never for accuracy) and the scaling chosen per matrix of the stack.
Its backward error is at most the unit roundoff for ||2^-s A||_1 <= theta_13 (Higham's Table
2.3).

The model's matrices mix units (m, m/s, N: entries from 1 to 1e9), so their 1-norm is far
larger than their spectrum and plain scaling and squaring would square 15 times and lose 8
digits. They are first balanced (B. N. Parlett and C. Reinsch, "Balancing a matrix for
calculation of eigenvalues and eigenvectors", Numer. Math. 13, 1969: a diagonal similarity
D^-1 A D by powers of 2, exact in floating point, one D for the whole stack), which is what
the 2009 algorithm of Al-Mohy and Higham in ``scipy.linalg.expm`` gets from its norm
estimates. ``tests/gear_sim_node/test_model_matrix_exponential.py`` compares with scipy.
Written here so that a simulation does not import scipy (about 0.3 s of a process's
start-up).
"""

from __future__ import annotations

import numpy as np

__all__ = ['expm']

#: theta_13 of Higham (2005), Table 2.3: the largest 1-norm for which the [13/13] Pade
#: approximant's backward error is below the unit roundoff 2^-53.
THETA_13 = 5.371920351148152
#: Coefficients b_0 .. b_13 of the [13/13] Pade approximant (Higham 2005, Eq. 2.3 and the
#: table after it).
_B = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
      129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
      40840800.0, 960960.0, 16380.0, 182.0, 1.0)


def expm(a: np.ndarray) -> np.ndarray:
    """e^A of a square matrix or of each matrix of a stack.

    Parameters
    ----------
    a : numpy.ndarray
        (..., n, n), real or complex, finite.

    Returns
    -------
    numpy.ndarray
        e^A, same shape; float64 (complex128 for complex input).
    """
    a = np.asarray(a)
    if a.ndim < 2 or a.shape[-1] != a.shape[-2]:
        msg = f'expm needs square matrices (..., n, n), got shape {a.shape}'
        raise ValueError(msg)
    dtype = np.complex128 if np.iscomplexobj(a) else np.float64
    stack = a.astype(dtype, copy=False).reshape(-1, a.shape[-1], a.shape[-1])
    if not np.all(np.isfinite(stack)):
        raise ValueError('expm needs finite matrices')
    d = _balancing(stack)
    stack = stack / d[None, :, None] * d[None, None, :]  # D^-1 A D
    norm = np.abs(stack).sum(axis=-2).max(axis=-1)  # 1-norm of each matrix
    with np.errstate(divide='ignore'):
        s = np.where(norm > THETA_13, np.ceil(np.log2(norm / THETA_13)), 0.0).astype(int)
    x = stack * np.exp2(-s.astype(float))[:, None, None]
    ident = np.eye(stack.shape[-1], dtype=dtype)
    x2 = x @ x
    x4 = x2 @ x2
    x6 = x2 @ x4
    b = _B
    u = x @ (x6 @ (b[13] * x6 + b[11] * x4 + b[9] * x2)
             + b[7] * x6 + b[5] * x4 + b[3] * x2 + b[1] * ident)
    v = (x6 @ (b[12] * x6 + b[10] * x4 + b[8] * x2)
         + b[6] * x6 + b[4] * x4 + b[2] * x2 + b[0] * ident)
    r = np.linalg.solve(v - u, v + u)
    for level in range(int(s.max(initial=0))):
        more = s > level
        r[more] = r[more] @ r[more]
    r = r * d[None, :, None] / d[None, None, :]  # e^A = D e^B D^-1
    return r.reshape(a.shape)


def _balancing(stack: np.ndarray) -> np.ndarray:
    """Powers of 2 d_i such that D^-1 A D has rows and columns of similar size.

    Parlett and Reinsch (1969), radix 2, 1-norms; one D for every matrix of ``stack``, from
    their largest magnitudes.
    """
    m = np.abs(stack).max(axis=0)
    n = m.shape[0]
    np.fill_diagonal(m, 0.0)
    d = np.ones(n)
    for _ in range(100):
        converged = True
        for i in range(n):
            # Off-diagonal sums of column i and row i of D^-1 M D.
            c = float((m[:, i] * (d[i] / d)).sum())
            r = float((m[i, :] * (d / d[i])).sum())
            if c == 0.0 or r == 0.0:
                continue
            total = c + r
            f = 1.0
            while c < r / 2.0:  # scaling d_i by f multiplies column i by f, row i by 1/f
                f *= 2.0
                c *= 4.0
            while c >= r * 2.0:
                f /= 2.0
                c /= 4.0
            if (c + r) / f < 0.95 * total:
                d[i] *= f
                converged = False
        if converged:
            break
    return d

