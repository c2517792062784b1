"""Piecewise-linear homeomorphisms (PLH) of the torus T^k (RHex seed, section II-A.2, Fig. 3).

A PLH is the triplet (P, Q, T) of the seed: domain vertices P (n, k), codomain vertices Q (n, k)
and a triangulation T, a list of k-simplices, each the k + 1 indices of its vertices. On the
torus a simplex may straddle a seam, so each simplex also says which lift of each vertex it
uses: ``P_shift`` and ``Q_shift`` (m, k+1, k) integers, the simplex's vertices in the covering
space R^k being ``P[T] + P_shift`` and ``Q[T] + Q_shift``. Coordinates are turns
(:mod:`gaitjax.phase`); a simplex whose codomain vertex shifts differ from its domain shifts
lets the map change how a loop winds (the hill-traversal gait, whose second virtual leg does not
recirculate, needs none: see :func:`virtual_biped`).

Evaluation at x in T^k (pure, jittable, any k >= 2; :func:`apply`):

1. for every simplex j take the lift of x nearest its centroid c_j, x_j = c_j + cdiff(x, c_j);
2. barycentric coordinates: solve E_j mu = x_j - v_j0 with E_j the (k, k) matrix of edge
   vectors v_jr - v_j0 as columns, lambda_j = (1 - sum mu, mu);
3. the simplex containing x is the one whose smallest barycentric coordinate is largest
   (exactly the containing one for points inside; the nearest one for points on a face, where
   both neighbours give the same value);
4. h(x) = wrap(sum_r lambda_jr w_jr) with w the simplex's codomain vertices.

Step 1 finds the right lift whenever every simplex lies within half a turn of its centroid
along every axis; :func:`check` demands it. The inverse is the same machinery with P and Q
(and their shifts) swapped (:func:`inverse`). Linear solves are unrolled Gaussian elimination
(no LAPACK call inside a vmapped rollout).

Validity (:func:`check`, on the host, float64): both vertex sets triangulate the torus exactly
once, i.e.

- every simplex is non-degenerate, and all domain (all codomain) simplices have one orientation
  (a simplex of the other orientation is *tangled*: folded over its neighbours);
- every simplex lies within half a turn of its centroid (see above);
- every (k-1)-face is shared by exactly two simplices, with the same relative lifts in the
  domain and in the codomain (else h would tear along it), lying on opposite sides of it
  (else they overlap);
- the volumes add up to the torus's, 1, in the domain and in the codomain (else the simplices
  cover it several times or not at all).

A closed, consistently oriented pseudo-manifold of total volume 1 mapped simplex-wise linearly
covers the torus with degree 1 and local degree +1 everywhere: once. A violation raises
:class:`~gaitjax.errors.UserError` naming the simplex. :func:`orientation_ok` is the traced part
of the check (orientations and extents), for vertices that move during an optimisation.

Construction for the virtual biped (end of section III): :func:`virtual_biped` puts the domain
vertices on the model gait, triangulates so that edges lie along it, and puts the corresponding
codomain vertices on the desired gait, so that h maps the model gait onto the polygon through
the codomain vertices: the generated gait is given by them.
"""

from __future__ import annotations

import itertools
import math
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from gaitjax.errors import UserError
from gaitjax.phase import cdiff, wrap

#: simplices must lie strictly within this many turns of their centroid along every axis
MAX_EXTENT = 0.5
#: relative tolerance of the volume sum, and the smallest |volume| of a non-degenerate simplex
VOLUME_TOL = 1e-6
DEGENERATE = 1e-12


class PLH(NamedTuple):
    """A piecewise-linear homeomorphism (P, Q, T) of T^k, with the lifts of each simplex.

    Attributes:
      P: (n, k) domain vertices, turns (array; may be traced).
      Q: (n, k) codomain vertices, turns (array; may be traced).
      T: (m, k + 1) int vertex indices of each simplex (static numpy).
      P_shift: (m, k + 1, k) int lift of each simplex vertex in the domain (static numpy).
      Q_shift: (m, k + 1, k) int lift of each simplex vertex in the codomain (static numpy).
    """

    P: object
    Q: object
    T: np.ndarray
    P_shift: np.ndarray
    Q_shift: np.ndarray

    @property
    def k(self) -> int:
        return int(np.shape(self.T)[1]) - 1


def inverse(h: PLH) -> PLH:
    """h^-1: the same triangulation with P and Q (and their lifts) swapped."""
    return PLH(h.Q, h.P, h.T, h.Q_shift, h.P_shift)


def simplices(h: PLH, codomain: bool = False):
    """(m, k + 1, k) vertices of every simplex in the covering space."""
    X, S = (h.Q, h.Q_shift) if codomain else (h.P, h.P_shift)
    return jnp.asarray(X)[np.asarray(h.T)] + jnp.asarray(S, dtype=jnp.asarray(X).dtype)


# ---- small dense linear algebra, unrolled (k is static and small) --------------------------------
def _inv_small(A):
    """Inverse of (..., k, k) matrices: closed form for k = 2, else Gauss-Jordan with partial
    pivoting unrolled in Python (no LAPACK call)."""
    k = A.shape[-1]
    if k == 2:
        a, b, c, d = A[..., 0, 0], A[..., 0, 1], A[..., 1, 0], A[..., 1, 1]
        det = a * d - b * c
        det = jnp.where(jnp.abs(det) > 1e-30, det, 1e-30)
        return jnp.stack([jnp.stack([d, -b], -1), jnp.stack([-c, a], -1)], -2) / det[..., None, None]
    M = jnp.concatenate([A, jnp.broadcast_to(jnp.eye(k, dtype=A.dtype), A.shape)], axis=-1)
    rows = jnp.arange(k)
    for col in range(k):
        # partial pivoting: swap row `col` with the row (>= col) of largest |entry| in this column
        mag = jnp.where(rows >= col, jnp.abs(M[..., :, col]), -1.0)
        piv = jnp.argmax(mag, axis=-1)
        r_col = M[..., col, :]
        r_piv = jnp.take_along_axis(M, piv[..., None, None], axis=-2)[..., 0, :]
        is_piv = rows == piv[..., None]
        M = jnp.where(is_piv[..., None], r_col[..., None, :], M)
        M = M.at[..., col, :].set(r_piv)
        p = M[..., col, col]
        p = jnp.where(jnp.abs(p) > 1e-30, p, 1e-30)
        M = M.at[..., col, :].set(M[..., col, :] / p[..., None])
        f = M[..., :, col]
        f = jnp.where(rows == col, 0.0, f)
        M = M - f[..., :, None] * M[..., col, None, :]
    return M[..., :, k:]


def _det_small(A):
    """Determinant of (..., k, k) matrices, by the permutation expansion (k! terms; host use)."""
    k = A.shape[-1]
    out = 0.0
    for perm in itertools.permutations(range(k)):
        sign = _perm_sign(perm)
        term = 1.0
        for r, c in enumerate(perm):
            term = term * A[..., r, c]
        out = out + sign * term
    return out


def _perm_sign(perm) -> int:
    perm = list(perm)
    sign = 1
    for i in range(len(perm)):
        while perm[i] != i:
            j = perm[i]
            perm[i], perm[j] = perm[j], perm[i]
            sign = -sign
    return sign


def signed_volumes(V):
    """Signed volumes (m,) of simplices V (m, k + 1, k): det(v_r - v_0) / k!."""
    E = V[:, 1:, :] - V[:, :1, :]
    k = E.shape[-1]
    if k == 2:
        det = E[:, 0, 0] * E[:, 1, 1] - E[:, 0, 1] * E[:, 1, 0]
    elif isinstance(E, np.ndarray):
        det = np.linalg.det(E)
    else:
        det = _det_small(E)
    return det / math.factorial(k)


# ---- evaluation (pure, jittable) -----------------------------------------------------------------
def barycentric(h: PLH, x):
    """Barycentric coordinates (m, k + 1) of the point x (k,) in every domain simplex, each with
    the lift of x nearest that simplex's centroid (steps 1-2 of the module docstring)."""
    V = simplices(h)
    c = jnp.mean(V, axis=1)
    xl = c + cdiff(x, c)
    E = jnp.swapaxes(V[:, 1:, :] - V[:, :1, :], -1, -2)  # (m, k, k): edge vectors as columns
    mu = jnp.einsum("mij,mj->mi", _inv_small(E), xl - V[:, 0, :])
    return jnp.concatenate([1.0 - jnp.sum(mu, axis=-1, keepdims=True), mu], axis=-1)


def locate(h: PLH, x):
    """(index of the simplex containing x, its barycentric coordinates (k + 1,))."""
    lam = barycentric(h, x)
    j = jnp.argmax(jnp.min(lam, axis=-1))
    return j, lam[j]


def apply_lifted(h: PLH, x):
    """h(x) as the lift given by the containing simplex's codomain vertices (not wrapped)."""
    j, lam = locate(h, x)
    W = simplices(h, codomain=True)[j]
    return lam @ W


def _apply_point(h: PLH, x):
    return wrap(apply_lifted(h, x))


def apply(h: PLH, x):
    """h(x) in [0, 1)^k for points x (..., k) (turns; any lift), the h of RHex eq. (3),
    phi = h(s). Pure and jittable."""
    import jax

    x = jnp.asarray(x)
    if x.ndim == 1:
        return _apply_point(h, x)
    flat = x.reshape(-1, x.shape[-1])
    return jax.vmap(lambda p: _apply_point(h, p))(flat).reshape(x.shape)


def apply_inverse(h: PLH, y):
    """h^-1(y), RHex eq. (4)'s transformation of the leg angles into the clock space."""
    return apply(inverse(h), y)


def orientation_ok(h: PLH, eps: float = 1e-9):
    """Traced validity: every simplex keeps one orientation in the domain and in the codomain and
    stays within half a turn of its centroid. (The face structure is static; :func:`check` it.)"""
    ok = jnp.array(True)
    for cod in (False, True):
        V = simplices(h, codomain=cod)
        vol = signed_volumes(V)
        ok &= jnp.all(vol > eps) | jnp.all(vol < -eps)
        c = jnp.mean(V, axis=1, keepdims=True)
        ok &= jnp.all(jnp.abs(V - c) < MAX_EXTENT)
    return ok


# ---- validity on the host ------------------------------------------------------------------------
def _fail(name: str, msg: str):
    raise UserError(f"invalid {name}: {msg}")


def check(h: PLH, name: str = "PLH") -> None:
    """Refuse a PLH that is not a homeomorphism of T^k (see the module docstring).

    Raises:
      UserError: one line naming the offending simplex (or face, or the covering count).
    """
    P = np.asarray(h.P, dtype=np.float64)
    Q = np.asarray(h.Q, dtype=np.float64)
    T = np.asarray(h.T)
    if P.ndim != 2 or P.shape[1] < 2:
        _fail(name, f"domain vertices must have shape (n, k) with k >= 2, got {P.shape}")
    n, k = P.shape
    if Q.shape != P.shape:
        _fail(name, f"codomain vertices have shape {Q.shape}, domain vertices {P.shape}")
    if T.ndim != 2 or T.shape[1] != k + 1 or not np.issubdtype(T.dtype, np.integer):
        _fail(name, f"the triangulation must be an (m, {k + 1}) integer array of vertex indices, "
                    f"got shape {T.shape}")
    m = T.shape[0]
    for S, what in ((h.P_shift, "domain"), (h.Q_shift, "codomain")):
        if np.shape(S) != (m, k + 1, k):
            _fail(name, f"{what} lifts must have shape {(m, k + 1, k)}, got {np.shape(S)}")
    if not (np.all(np.isfinite(P)) and np.all(np.isfinite(Q))):
        _fail(name, "vertices must be finite")
    bad = np.flatnonzero((T < 0).any(1) | (T >= n).any(1))
    if bad.size:
        _fail(name, f"simplex {bad[0]} has a vertex index outside 0..{n - 1}")
    Ps, Qs = np.asarray(h.P_shift, np.int64), np.asarray(h.Q_shift, np.int64)

    # orientation, degeneracy, extent
    for cod, what in ((False, "domain"), (True, "codomain")):
        V = (Q if cod else P)[T] + (Qs if cod else Ps)
        vol = signed_volumes(V)
        for j in np.flatnonzero(np.abs(vol) < DEGENERATE):
            _fail(name, f"simplex {j} (vertices {T[j].tolist()}) is degenerate in the {what}")
        sign = 1.0 if np.sum(vol > 0) >= np.sum(vol < 0) else -1.0
        ref = int(np.flatnonzero(np.sign(vol) == sign)[0])
        for j in np.flatnonzero(np.sign(vol) != sign):
            _fail(name, f"simplex {j} (vertices {T[j].tolist()}) is tangled in the {what}: its "
                        f"orientation is opposite to that of simplex {ref}")
        ext = np.abs(V - V.mean(axis=1, keepdims=True)).max(axis=1)  # (m, k)
        over = np.argwhere(ext >= MAX_EXTENT)
        if over.size:
            j, a = over[0]
            _fail(name, f"simplex {j} (vertices {T[j].tolist()}) reaches half a turn or more from "
                        f"its centre along axis {a} in the {what}; subdivide it")
        total = float(np.sum(np.abs(vol)))
        if abs(total - 1.0) > VOLUME_TOL * max(1.0, m):
            _fail(name, f"the {what} simplices have total volume {total:.6g}, not 1: they cover the "
                        f"torus {total:.3g} times (simplices missing or overlapping)")
    # faces: each shared by exactly two simplices, same relative lifts, opposite sides
    dom_sign = np.sign(signed_volumes(P[T] + Ps))
    faces: dict[tuple, list] = {}
    for j in range(m):
        for i in range(k + 1):
            rest = [r for r in range(k + 1) if r != i]
            order = sorted(rest, key=lambda r: (int(T[j, r]), tuple(Ps[j, r])))
            perm = [order.index(r) for r in rest]
            key = tuple((int(T[j, r]), tuple((Ps[j, r] - Ps[j, order[0]]).tolist())) for r in order)
            cod_rel = tuple(tuple((Qs[j, r] - Qs[j, order[0]]).tolist()) for r in order)
            orient = (-1) ** i * _perm_sign(perm) * dom_sign[j]
            faces.setdefault(key, []).append((j, i, cod_rel, orient))
    for key, owners in faces.items():
        j, i = owners[0][0], owners[0][1]
        verts_ = [v for v, _ in key]
        if len(owners) == 1:
            _fail(name, f"simplex {j}'s face {verts_} (opposite its vertex {T[j, i]}) has no "
                        "neighbour: the triangulation does not close up over the torus")
        if len(owners) > 2:
            others = [o[0] for o in owners[1:]]
            _fail(name, f"simplex {j}'s face {verts_} is shared by simplices {[j] + others}: "
                        "they overlap")
        (j1, _, c1, o1), (j2, _, c2, o2) = owners
        if c1 != c2:
            _fail(name, f"simplices {j1} and {j2} share the face {verts_} in the domain but not in "
                        "the codomain (different lifts): the map would tear along it")
        if o1 == o2:
            _fail(name, f"simplices {j1} and {j2} lie on the same side of their shared face "
                        f"{verts_}: they overlap")


# ---- constructions -------------------------------------------------------------------------------
def kuhn_triangulation(k: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Kuhn (Freudenthal) triangulation of T^k on an n^k grid: every cube split into k!
    simplices along the permutations of the axes, each positively oriented.

    Returns (P (n^k, k) turns, T (n^k k!, k + 1), shifts (n^k k!, k + 1, k)); with Q = P and
    the same shifts it is the identity PLH.
    """
    if k < 2 or n < 2:
        raise ValueError("kuhn_triangulation needs k >= 2 and n >= 2")
    grid = np.array(list(itertools.product(range(n), repeat=k)), dtype=np.int64)
    index = {tuple(p): i for i, p in enumerate(grid)}
    T, S = [], []
    for corner in grid:
        for perm in itertools.permutations(range(k)):
            pts = [corner.copy()]
            for ax in perm:
                p = pts[-1].copy()
                p[ax] += 1
                pts.append(p)
            if _perm_sign(perm) < 0:  # make every simplex positively oriented
                pts[-2], pts[-1] = pts[-1], pts[-2]
            T.append([index[tuple(p % n)] for p in pts])
            S.append([p // n for p in pts])
    return grid / n, np.array(T, dtype=np.int64), np.array(S, dtype=np.int64)


def identity_plh(k: int, n: int = 3) -> PLH:
    """The identity map of T^k as a PLH on the Kuhn triangulation (for tests and as a start)."""
    P, T, S = kuhn_triangulation(k, n)
    return PLH(P, P.copy(), T, S, S.copy())


def virtual_biped_topology(n_vertices: int, sub: int, A, B):
    """Static part of :func:`virtual_biped`: (T, P_shift, Q_shift) for n_vertices * sub gait
    vertices and as many mid vertices."""
    A = np.asarray(A, dtype=np.int64)
    B = np.asarray(B, dtype=np.int64)
    ng = n_vertices * sub
    e2 = np.array([0, 1], dtype=np.int64)
    z = np.zeros(2, dtype=np.int64)
    T, Ps, Qs = [], [], []
    for j in range(ng):
        jn = (j + 1) % ng
        last = j == ng - 1
        sd, sc = (A, B) if last else (z, z)
        tri = [
            ((j, z, z), (jn, sd, sc), (ng + jn, sd, sc)),            # lower strip
            ((j, z, z), (ng + jn, sd, sc), (ng + j, z, z)),
            ((ng + j, z, z), (ng + jn, sd, sc), (jn, sd + e2, sc + e2)),   # upper strip
            ((ng + j, z, z), (jn, sd + e2, sc + e2), (j, e2, e2)),
        ]
        for t in tri:
            T.append([v for v, _, _ in t])
            Ps.append([s for _, s, _ in t])
            Qs.append([s for _, _, s in t])
    return np.array(T, np.int64), np.array(Ps, np.int64), np.array(Qs, np.int64)


def virtual_biped(u, g, A=(1, 1), B=(1, 1), sub: int = 5) -> PLH:
    """A PLH of T^2 that maps the model gait onto the polygon through given gait vertices.

    Args:
      u: (N,) positions of the vertices along the model gait, in clock turns, u_0 = 0 <
        u_1 < ... < u_{N-1} < 1; the model gait is the template cycle of RHex eq. (2), the line
        s = u A through the origin.
      g: (N, 2) the corresponding points of the desired gait (turns, virtual leg angles /
        2 pi), lifted so that consecutive points are near; the cycle closes with g_N = g_0 + B.
      A: rotation vector of the model gait, (1, A_2): virtual leg 1 recirculates once a cycle.
      B: rotation vector of the desired gait, (1, B_2) (B_2 = 0: leg 2 does not recirculate).
      sub: each segment is split into this many pieces (the same fraction in domain and
        codomain, so the gait is unchanged) to keep every simplex small (static).

    The annulus between the gait and its copy one turn up along axis 2 is split into two strips
    by the gait shifted half a turn along axis 2, in the domain and in the codomain, and each
    strip into triangles with vertical sides. Valid when the first coordinate increases along
    both gaits (virtual leg 1 moves forward) and no piece spans too much; check it with
    :func:`check`. ``u`` and ``g`` may be traced (the topology is static).
    """
    A = np.asarray(A, dtype=np.int64)
    B = np.asarray(B, dtype=np.int64)
    if A.shape != (2,) or B.shape != (2,) or A[0] != 1 or B[0] != 1:
        raise ValueError(f"virtual_biped needs rotation vectors (1, a) and (1, b), got {A}, {B}")
    u = jnp.asarray(u)
    g = jnp.asarray(g)
    N = u.shape[0]
    u_next = jnp.concatenate([u[1:], u[:1] + 1.0])
    g_next = jnp.concatenate([g[1:], g[:1] + jnp.asarray(B, g.dtype)], axis=0)
    t = jnp.arange(sub, dtype=u.dtype) / sub  # (sub,)
    us = (u[:, None] + t[None, :] * (u_next - u)[:, None]).reshape(-1)  # (N sub,)
    gs = (g[:, None, :] + t[None, :, None] * (g_next - g)[:, None, :]).reshape(-1, 2)
    m = us[:, None] * jnp.asarray(A, u.dtype)[None, :]  # model gait points, RHex eq. (2)'s template
    half = jnp.asarray([0.0, 0.5], dtype=g.dtype)
    P = jnp.concatenate([m, m + half], axis=0)
    Q = jnp.concatenate([gs, gs + half], axis=0)
    T, Ps, Qs = virtual_biped_topology(N, sub, A, B)
    return PLH(P, Q, T, Ps, Qs)
