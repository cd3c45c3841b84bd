"""The paper's procedure Forward-Proj (paper §6), implemented faithfully.

Data structures (paper §6):

* the *hyperrectangle boundary model* of the pose-uncertainty box: every face of the n_pose-D box
  (n_pose = 6, or 3 in planar mode) is a sign vector ``f ∈ {−1, 0, +1}^n_pose`` (coordinate j at
  its lower bound, free, or at its upper bound); a face of pose dimension d lifts to a facet of
  dimension ``t + d`` of R_0 in R^{t+6} (the tolerance variables are free on it).  Adjacency is
  containment between faces of consecutive dimension;
* for each facet f, ``basis(f)`` (a basis of its vector space in R^{t+6}) and ``point(f)``;
* k linearized C-surface descriptors (N_1, D_1) .. (N_k, D_k) of the current contact state and
  (N_{k+1}, D_{k+1}) of the new contact;
* REGION_i, FORWARD_i: lists of halfspaces ``N · X <= D``; FACES_i, EDGES_i: the
  (t+5−k)- and (t+4−k)-dimensional facets of R_i.

Subroutines: :func:`projdir`, :func:`exterior`, :func:`perp`, :func:`halfspace`,
:func:`projpoint`, :func:`solvesys`, :func:`top`; the procedure: :func:`forward_proj` (one step,
returning FORWARD_i and REGION_{i+1}), iterated over a PNT by :func:`forward_proj_chain`.

Errata applied (DESIGN §12): the listing has one ``Endfor`` too many after the EDGES loop; the
volume the procedure computes is FORWARD_i (the text after the listing says FORWARD_{i+1}).

Interpretation (fig. 5c is a picture, the text gives no sign): the lateral direction u of
projdir is oriented *outward*, i.e. so that ``u · (|N_f2·v| N_f1 + |N_f1·v| N_f2) > 0`` for the
halfspace normals N_f1, N_f2 of the two facets adjacent to g — the combination of the two
outward normals that is orthogonal to v — so the tilted velocity w_g leans away from R_i.

Known limitation of the paper's construction (DESIGN §6): Γ_g supports the swept volume only
when basis(g) ⊥ v; otherwise FORWARD_i misses reachable poses (see :mod:`fmkernel.sound_proj`).

Exact mode: ``perp`` is a nullspace (``flint.fmpz_mat.nullspace`` after clearing denominators),
Gram–Schmidt unnormalized; the tilt ``tan ε = sin ε / cos ε`` and the ratio ``|v| / |u|`` are
rounded *outward* to rationals (the tilted direction leans at least as far out as the true cone
edge), and every rounding is recorded in :attr:`ForwardProjStep.notes`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from .errors import InputError
from .lp import LPResult, LPStatus, solve
from .numbers import Mode
from .pnt import PNT, surface_row
from .polytope import HPolytope
from .space import Space
from .uncertainty import (
    VelocityError,
    as_vector,
    dot,
    nullspace,
    pose_indices,
    sqrt_upper,
    tangent_basis,
    to_float,
    tolerance_indices,
    trig_outward,
)

__all__ = [
    "BoxModel",
    "Facet",
    "ForwardProjStep",
    "PaperMiss",
    "PaperRegion",
    "exterior",
    "forward_polytope",
    "forward_proj",
    "forward_proj_chain",
    "forward_proj_pnt",
    "halfspace",
    "initial_paper_region",
    "paper_misses",
    "perp",
    "projdir",
    "projpoint",
    "region_polytope",
    "solvesys",
    "top",
    "verify_forward",
]

Face = tuple[int, ...]
Half = tuple[np.ndarray, Any]


# ---------------------------------------------------------------------------------------------
# the hyperrectangle boundary model
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BoxModel:
    """Adjacency graph of the 0- to (n_pose−1)-dimensional faces of the pose box (paper §6).

    A face is a sign vector over the pose variables: −1 (at the lower bound), 0 (free),
    +1 (at the upper bound).  Its pose dimension is the number of zeros; lifted to R^{t+n_pose}
    its dimension is ``t + pose_dim``.

    Examples
    --------
    >>> m = BoxModel(6, 2)
    >>> len(m.faces_of_dim(5)), len(m.faces_of_dim(4)), m.lifted_dim((1, 0, 0, 0, 0, 0))
    (12, 60, 7)
    """

    n_pose: int
    t: int

    def faces_of_dim(self, d: int) -> tuple[Face, ...]:
        """All faces of pose dimension d, in a fixed order."""
        if not 0 <= d < self.n_pose:
            return ()
        out = []
        for fixed in itertools.combinations(range(self.n_pose), self.n_pose - d):
            for signs in itertools.product((-1, 1), repeat=len(fixed)):
                f = [0] * self.n_pose
                for j, s in zip(fixed, signs, strict=True):
                    f[j] = s
                out.append(tuple(f))
        return tuple(out)

    @staticmethod
    def pose_dim(f: Face) -> int:
        return sum(1 for s in f if s == 0)

    def lifted_dim(self, f: Face) -> int:
        return self.t + self.pose_dim(f)

    @staticmethod
    def superfaces(f: Face) -> tuple[Face, ...]:
        """Faces of one dimension more that contain f (free one fixed coordinate)."""
        return tuple((*f[:j], 0, *f[j + 1:]) for j, s in enumerate(f) if s != 0)

    @staticmethod
    def subfaces(f: Face) -> tuple[Face, ...]:
        """Faces of one dimension less contained in f (fix one free coordinate)."""
        return tuple((*f[:j], s, *f[j + 1:]) for j, x in enumerate(f) if x == 0
                     for s in (-1, 1))


@dataclass(frozen=True, eq=False)
class Facet:
    """A facet of an uncertainty region: its box face and affine space ``point + span(basis)``.

    Attributes
    ----------
    face : tuple of int
        Sign vector in the boundary model.
    basis : ndarray of shape (d, n)
        ``basis(f)``: rows spanning the facet's vector space in R^{t+6}.
    point : ndarray of shape (n,)
        ``point(f)``.
    halfspace : (N, D) or None
        For facets in FACES_i: the halfspace ``N · X <= D`` of R_i bounded by the facet.
    """

    face: Face
    basis: np.ndarray
    point: np.ndarray
    halfspace: Half | None = None


@dataclass(frozen=True, eq=False)
class PaperRegion:
    """R_i in the paper's representation (paper §6).

    ``R_i = {X : N_j · X = D_j (j <= k), N · X <= D for (N, D) in REGION_i}`` together with the
    tolerance bounds Γ^± (the space's bounds, invariant for every R_i).
    """

    space: Space
    mode: Mode
    model: BoxModel
    surfaces: tuple[Half, ...]
    region: tuple[Half, ...]
    faces: Mapping[Face, Facet]
    edges: Mapping[Face, Facet]
    point: np.ndarray

    @property
    def k(self) -> int:
        return len(self.surfaces)


@dataclass(frozen=True, eq=False)
class ForwardProjStep:
    """Result of one Forward-Proj call.

    Attributes
    ----------
    forward : tuple of (N, D)
        FORWARD_i: with the C-surfaces of the current state (and the tolerance bounds) it
        defines the forward-projection volume F_i (see :func:`forward_polytope`).
    region : PaperRegion
        R_{i+1} (its ``region`` is REGION_{i+1}).
    start : PaperRegion
        R_i.
    exterior_facets : tuple of face
        The facets g of EDGES_i for which ``exterior(g, w_g)`` held.
    directions : dict face → w_g
    notes : tuple of str
        Outward roundings made in exact mode.
    velocity : ndarray of shape (n,)
        The command velocity v_i.
    """

    forward: tuple[Half, ...]
    region: PaperRegion
    start: PaperRegion
    exterior_facets: tuple[Face, ...]
    directions: Mapping[Face, np.ndarray]
    notes: tuple[str, ...]
    velocity: np.ndarray


# ---------------------------------------------------------------------------------------------
# the subroutines
# ---------------------------------------------------------------------------------------------
def _is_zero(x: Any, mode: Mode, tol: float = 1e-12) -> bool:
    return x == 0 if mode is Mode.EXACT else abs(float(x)) <= tol


def _sign(x: Any, mode: Mode) -> int:
    if _is_zero(x, mode):
        return 0
    return 1 if x > 0 else -1


def _norm_up(x: np.ndarray, mode: Mode) -> Any:
    """|x| (float), or a rational upper bound of it (exact mode)."""
    if mode is Mode.EXACT:
        return sqrt_upper(Fraction(dot(x, x)))
    return float(np.linalg.norm(np.asarray(x, dtype=float)))


def perp(vectors: Sequence[np.ndarray] | np.ndarray, n: int, mode: Mode = Mode.FLOAT) -> np.ndarray:
    """perp({u_1..u_m}): rows spanning the orthogonal complement of span{u_1..u_m} in R^n.

    Returns ``n − rank`` rows (orthonormal in float mode; orthogonal, unnormalized, in exact
    mode: a flint nullspace followed by Gram–Schmidt).
    """
    return nullspace(list(vectors), n, mode)


def halfspace(N: np.ndarray, D: Any, p: np.ndarray) -> Half:
    """halfspace(N, D, p): ``(N, D)`` if ``N · p <= D``, else ``(−N, −D)``."""
    if dot(N, p) <= D:
        return N, D
    return -N, -D


def projpoint(p: np.ndarray, w: np.ndarray, N: np.ndarray, D: Any) -> np.ndarray:
    """projpoint(p, w, N, D): the intersection of the line ``p + s w`` with ``N · X = D``."""
    nw = dot(N, w)
    if nw == 0 or (not isinstance(nw, Fraction) and abs(nw) < 1e-15):
        raise InputError("projpoint: the projection direction is parallel to the new C-surface",
                         fix="choose a command velocity with a component along its normal")
    return p + w * ((D - dot(N, p)) / nw)


def solvesys(rows: Sequence[Half], n: int, mode: Mode = Mode.FLOAT) -> np.ndarray:
    """solvesys((N_1, D_1), ..): a point satisfying ``N_i · X = D_i`` (least-norm solution).

    Raises
    ------
    InputError
        If the system is inconsistent.
    """
    if not rows:
        return as_vector([0] * n, mode)
    A = np.array([as_vector(N, mode) for N, _ in rows], dtype=object if mode is Mode.EXACT
                 else float).reshape(len(rows), n)
    b = as_vector([D for _, D in rows], mode)
    if mode is Mode.FLOAT:
        x, *_ = np.linalg.lstsq(A, b, rcond=None)
        if np.max(np.abs(A @ x - b)) > 1e-9 * max(1.0, float(np.max(np.abs(b)))):
            raise InputError("solvesys: inconsistent C-surface system")
        return np.asarray(x, dtype=float)
    from .numbers import fmpq_mat_to_array, to_fmpq_mat

    # least-norm solution x = A_k^T (A_k A_k^T)^{-1} b_k over independent rows A_k
    # independent rows of A = pivot columns of the reduced row echelon form of A^T
    Rt, rank = to_fmpq_mat(A).transpose().rref()
    keep = []
    for i in range(int(rank)):
        keep.append(next(j for j in range(Rt.ncols()) if Rt[i, j] != 0))
    Ak, bk = A[keep], b[keep]
    Mk = to_fmpq_mat(Ak)
    G = Mk * Mk.transpose()
    y = G.solve(to_fmpq_mat(bk.reshape(-1, 1)))
    x = fmpq_mat_to_array(Mk.transpose() * y).reshape(-1)
    if any(dot(A[i], x) != b[i] for i in range(len(rows))):
        raise InputError("solvesys: inconsistent C-surface system")
    return np.array(x, dtype=object)


def exterior(w_g: np.ndarray, N_f1: np.ndarray, N_f2: np.ndarray, mode: Mode = Mode.FLOAT) -> bool:
    """exterior(g, w_g): ``sign(w_g · N_f1) != sign(w_g · N_f2)``.

    N_f1, N_f2 are the halfspace normals of the two facets adjacent to g.
    """
    return _sign(dot(w_g, N_f1), mode) != _sign(dot(w_g, N_f2), mode)


def top(H: Half, v: np.ndarray) -> bool:
    """top(H, v): True iff v points into the halfspace ``H = (N, D)``, i.e. ``N · v < 0``."""
    N, _ = H
    nv = dot(N, v)
    return bool(nv < 0) and not (not isinstance(nv, Fraction) and abs(nv) < 1e-15)


def projdir(basis_g: np.ndarray, v: np.ndarray, normals: Sequence[np.ndarray],
            error: VelocityError, outward: np.ndarray, space: Space,
            mode: Mode = Mode.FLOAT) -> tuple[np.ndarray, str]:
    """projdir(g, v_i): ``w_g = sin ε_v(u) u + cos ε_v(u) v`` with ``u ⊥ v, basis(g), N_1..N_k``.

    When g is transverse to v the lateral space ``perp(v, basis(g), N_1..N_k)`` is 1-D and u is
    its generator, oriented by ``outward``.  When ``v ∈ span(basis(g))`` (g is not transverse to
    v, e.g. an edge of an axis-aligned box parallel to an axis-aligned v) the lateral space is
    2-D; u is then the projection of ``outward`` onto it (the caller passes the outward bisector
    of the two facets adjacent to g, which lies in that space), and :func:`exterior` decides
    with the sign test — it returns False, as it must: the image of g along v has dimension
    one less than a facet of R_{i+1}, so g cannot project to a boundary facet.  If the
    projection is 0 there is no u, and ``w_g = v`` (again not exterior).

    Parameters
    ----------
    basis_g : ndarray of shape (d, n)
    v : ndarray of shape (n,)
        The command velocity.
    normals : N_1..N_k of the current contact state.
    error : VelocityError
        ε_v is evaluated at the unit lateral direction (pose components of û, float).
    outward : ndarray of shape (n,)
        Orientation of u (see the module docstring): ``u · outward > 0``.

    Returns
    -------
    w_g : ndarray of shape (n,)
        Unit in float mode; in exact mode ``v + c u`` with c a rational upper bound of
        ``tan ε · |v| / |u|`` (outward rounding).
    note : str
        The rounding made (exact mode) or ``""``.
    """
    n = space.dim
    U = perp([v, *list(basis_g), *normals], n, mode)
    if U.shape[0] == 1:
        u = U[0]
    elif U.shape[0] == 2 and perp([*list(basis_g), *normals], n, mode).shape[0] == 2:
        # v ∈ span(basis(g), N_1..N_k): g is not transverse to v (it sweeps only itself).
        # The lateral space is 2-D; u is the projection of ``outward`` onto it.
        u = sum((U[r] * (dot(outward, U[r]) / dot(U[r], U[r])) for r in range(2)),
                as_vector([0] * n, mode))
        if all(_is_zero(x, mode) for x in u):
            return np.array(v, dtype=object if mode is Mode.EXACT else float), (
                "projdir: no lateral direction u (outward direction ⊥ the lateral space): "
                "w_g = v")
    else:
        raise InputError(f"projdir: the lateral direction u ⊥ v, basis(g), N_1..N_k is "
                         f"{U.shape[0]}-dimensional (expected 1, or 2 with v ∈ "
                         "span(basis(g))): degenerate facet",
                         fix="perturb the command velocity off the facet directions")
    if dot(u, outward) < 0:
        u = -u
    uf = to_float(u)
    uhat = uf / np.linalg.norm(uf)
    pidx = pose_indices(space)
    if mode is Mode.FLOAT:
        eps = error.epsilon(uhat[pidx])
        vf = np.asarray(v, dtype=float)
        return math.sin(eps) * uhat + math.cos(eps) * vf / np.linalg.norm(vf), ""
    eps_q = error.epsilon_exact(uhat[pidx])
    s_hi, c_lo = trig_outward(eps_q)
    if s_hi == 0:
        return np.array(v, dtype=object), ""
    tan_hi = s_hi / c_lo
    c = sqrt_upper(tan_hi * tan_hi * dot(v, v) / dot(u, u))
    note = (f"projdir: sin ε, cos ε of ε = {float(eps_q)!r} rounded outward to {s_hi}, {c_lo}; "
            f"tilt |v|/|u|·tan ε rounded up to {c}")
    return np.array(v, dtype=object) + u * c, note


# ---------------------------------------------------------------------------------------------
# R_0 and the procedure
# ---------------------------------------------------------------------------------------------
def _unit(n: int, j: int, mode: Mode) -> np.ndarray:
    out = as_vector([0] * n, mode)
    out[j] = out[j] + 1
    return out


def initial_paper_region(space: Space, half_widths: Sequence[Any], center: Sequence[Any] | None
                         = None, mode: Mode = Mode.FLOAT) -> PaperRegion:
    """R_0 with FACES_0, EDGES_0 and REGION_0 initialized as in paper §6.

    FACES_0 / EDGES_0 hold the pose-uncertainty-related facets of dimension t + n_pose − 1 and
    t + n_pose − 2 (12 and 60 for 6 pose dofs), REGION_0 the halfspaces of FACES_0; the 2t
    tolerance facets Γ^± are the bounds of the tolerance variables of ``space``.
    """
    pidx, tidx = pose_indices(space), tolerance_indices(space)
    n, n_p = space.dim, len(pidx)
    if n_p < 2:
        raise InputError("the boundary model needs at least 2 pose variables")
    for c in tidx:
        var = space.variables[c]
        if var.lower is None or var.upper is None:
            raise InputError(f"tolerance variable {var.name} needs both bounds", field=var.name)
    h = as_vector(half_widths, mode)
    c0 = as_vector([0] * n_p if center is None else center, mode)
    if h.shape != (n_p,) or c0.shape != (n_p,):
        raise InputError(f"give {n_p} pose half-widths and center coordinates",
                         field="half_widths")
    model = BoxModel(n_p, len(tidx))

    def facet(f: Face, with_half: bool) -> Facet:
        basis = [_unit(n, pidx[j], mode) for j, s in enumerate(f) if s == 0]
        basis += [_unit(n, c, mode) for c in tidx]
        point = as_vector([0] * n, mode)
        for j, s in enumerate(f):
            point[pidx[j]] = c0[j] + s * h[j]
        B = np.array(basis, dtype=object if mode is Mode.EXACT else float).reshape(len(basis), n)
        hs = None
        if with_half:
            j = next(i for i, s in enumerate(f) if s != 0)
            N = _unit(n, pidx[j], mode) * f[j]
            hs = (N, dot(N, point))
        return Facet(f, B, point, hs)

    faces = {f: facet(f, True) for f in model.faces_of_dim(n_p - 1)}
    edges = {f: facet(f, False) for f in model.faces_of_dim(n_p - 2)}
    region = tuple(fc.halfspace for fc in faces.values() if fc.halfspace is not None)
    p0 = as_vector([0] * n, mode)
    p0[pidx] = c0
    return PaperRegion(space, mode, model, (), region, faces, edges, p0)


def _two_adjacent(g: Face, faces: Mapping[Face, Facet], model: BoxModel) -> tuple[Facet, Facet]:
    adj = [faces[f] for f in model.superfaces(g) if f in faces]
    if len(adj) != 2:
        raise InputError(f"facet {g} is adjacent to {len(adj)} facets of the region (the "
                         "procedure assumes 2): degenerate projection",
                         fix="perturb the command velocity")
    return adj[0], adj[1]


def forward_proj(R: PaperRegion, v: Any, new_surface: tuple[Any, Any], p_next: Any,
                 error: VelocityError) -> ForwardProjStep:
    """Procedure Forward-Proj (paper §6): forward-project R_i along v_i onto (N_{k+1}, D_{k+1}).

    Parameters
    ----------
    R : PaperRegion
        R_i (from :func:`initial_paper_region` or a previous step).
    v : array of shape (n_pose,) or (n,)
        Command velocity v_i (pose variables only).
    new_surface : (N_{k+1}, D_{k+1})
        The new primitive contact's C-surface in the generalized space.
    p_next : array of shape (n_pose,) or (n,)
        The target pose p_{i+1} = dX_{i+1} (tolerance components 0 if only pose is given).
    error : VelocityError

    Returns
    -------
    ForwardProjStep
        FORWARD_i and R_{i+1} (REGION_{i+1}, FACES_{i+1}, EDGES_{i+1}).
    """
    space, mode, model = R.space, R.mode, R.model
    n = space.dim
    pidx = pose_indices(space)

    def full(x: Any, what: str) -> np.ndarray:
        vec = as_vector(x, mode)
        if vec.shape == (len(pidx),):
            out = as_vector([0] * n, mode)
            out[pidx] = vec
            return out
        if vec.shape != (n,):
            raise InputError(f"{what} has {vec.shape[0]} coordinates", field=what)
        return vec

    vi = full(v, "velocity")
    if any(not _is_zero(vi[c], mode) for c in range(n) if c not in pidx):
        raise InputError("a velocity moves pose variables only", field="velocity")
    p1 = full(p_next, "p_next")
    Nn, Dn = as_vector(new_surface[0], mode), as_vector([new_surface[1]], mode)[0]
    normals = [N for N, _ in R.surfaces]
    for j, (N, D) in enumerate((*R.surfaces, (Nn, Dn))):
        gap = dot(N, p1) - D
        if not _is_zero(gap, mode, 1e-9):
            raise InputError(f"the target pose p_(i+1) is off C-surface {j + 1} by {float(gap)} "
                             "(halfspace() orients every Γ_g by it)", field="p_next",
                             fix="give dX_(i+1) = dX_i + s v_i on the new contact's C-surface")
    FORWARD: list[Half] = []
    REGION: list[Half] = []
    FACES: dict[Face, Facet] = {}
    EDGES: dict[Face, Facet] = {}
    notes: list[str] = []
    ext: list[Face] = []
    dirs: dict[Face, np.ndarray] = {}
    for g, fg in R.edges.items():
        f1, f2 = _two_adjacent(g, R.faces, model)
        assert f1.halfspace is not None and f2.halfspace is not None
        N1, N2 = f1.halfspace[0], f2.halfspace[0]
        outward = N1 * abs(dot(N2, vi)) + N2 * abs(dot(N1, vi))
        if all(_is_zero(x, mode) for x in outward):
            # N_f1 · v = N_f2 · v = 0 (v ∈ span(basis(g))): the outward bisector N̂_f1 + N̂_f2
            outward = N1 * _norm_up(N2, mode) + N2 * _norm_up(N1, mode)
        w_g, note = projdir(fg.basis, vi, normals, error, outward, space, mode)
        dirs[g] = w_g
        if note:
            notes.append(f"{g}: {note}")
        if exterior(w_g, N1, N2, mode):
            ext.append(g)
            # Build the (t+5−k)-dim affine space Γ_g swept out by g
            basis_G = [*list(fg.basis), w_g]
            NG = perp([*basis_G, *normals], n, mode)
            if NG.shape[0] != 1:
                raise InputError(f"perp(basis(Γ_g) ∪ N) for facet {g} is {NG.shape[0]}-dim "
                                 "(expected 1): degenerate", fix="perturb the velocity")
            N_g = NG[0]
            D_g = dot(N_g, fg.point)
            H = halfspace(N_g, D_g, p1)
            FORWARD.append(H)
            REGION.append(H)
            # Update g's affine space to represent its projected image
            point = projpoint(fg.point, w_g, Nn, Dn)
            basis = perp([N_g, *normals, Nn], n, mode)
            FACES[g] = Facet(g, basis, point, H)
            for g2 in model.subfaces(g):
                if g2 not in EDGES:
                    EDGES[g2] = Facet(g2, np.zeros((0, n)), as_vector([0] * n, mode))
    surfaces_next = (*R.surfaces, (Nn, Dn))
    for g2 in list(EDGES):
        a1, a2 = _two_adjacent(g2, FACES, model)
        assert a1.halfspace is not None and a2.halfspace is not None
        basis = perp([a1.halfspace[0], a2.halfspace[0], *[N for N, _ in surfaces_next]], n, mode)
        point = solvesys([a1.halfspace, a2.halfspace, *surfaces_next], n, mode)
        EDGES[g2] = Facet(g2, basis, point)
    # Seal off the "top" of the forward-projection volume
    for H in R.region:
        if top(H, vi):
            FORWARD.append(H)
    # Seal off the "bottom" of the forward-projection volume
    FORWARD.append(halfspace(Nn, Dn, R.point))
    R_next = PaperRegion(space, mode, model, surfaces_next, tuple(REGION), FACES, EDGES, p1)
    return ForwardProjStep(tuple(FORWARD), R_next, R, tuple(ext), dirs, tuple(notes), vi)


def forward_proj_chain(R0: PaperRegion, velocities: Sequence[Any],
                       surfaces: Sequence[tuple[Any, Any]], targets: Sequence[Any],
                       error: VelocityError) -> tuple[ForwardProjStep, ...]:
    """Iterate Forward-Proj over a PNT: step i projects R_i along ``velocities[i]`` onto
    ``surfaces[i]``, with target pose ``targets[i]`` (= dX_{i+1})."""
    if not len(velocities) == len(surfaces) == len(targets):
        raise InputError("give one velocity, one new C-surface and one target pose per step",
                         field="pnt")
    out: list[ForwardProjStep] = []
    R = R0
    for v, s, p in zip(velocities, surfaces, targets, strict=True):
        st = forward_proj(R, v, s, p, error)
        out.append(st)
        R = st.region
    return tuple(out)


def _scaled(H: Half, mode: Mode) -> Half:
    """(N, D) divided by max |N_j| (exact mode): the same halfspace with entries in [−1, 1], so
    that a float view of the polytope never overflows."""
    N, D = H
    if mode is not Mode.EXACT:
        return N, D
    m = max((abs(Fraction(q)) for q in N), default=Fraction(0))
    if m == 0:
        return N, D
    return np.array([Fraction(q) / m for q in N], dtype=object), Fraction(D) / m


def _polytope(space: Space, mode: Mode, eq: Sequence[Half], ub: Sequence[Half],
              labels_ub: Sequence[str]) -> HPolytope:
    eq = [_scaled(H, mode) for H in eq]
    ub = [_scaled(H, mode) for H in ub]
    return HPolytope.build(space, A_eq=[N for N, _ in eq], b_eq=[D for _, D in eq],
                           A_ub=[N for N, _ in ub], b_ub=[D for _, D in ub], mode=mode,
                           labels_eq=[f"surface {j + 1}" for j in range(len(eq))],
                           labels_ub=list(labels_ub))


def forward_polytope(step: ForwardProjStep) -> HPolytope:
    """F_i: FORWARD_i ∩ the C-surfaces of R_i's state ∩ the tolerance bounds (an HPolytope)."""
    R = step.start
    return _polytope(R.space, R.mode, R.surfaces, step.forward,
                     [f"FORWARD[{j}]" for j in range(len(step.forward))])


def region_polytope(R: PaperRegion) -> HPolytope:
    """R_i: REGION_i ∩ its C-surfaces ∩ the tolerance bounds (an HPolytope)."""
    return _polytope(R.space, R.mode, R.surfaces, R.region,
                     [f"REGION[{j}]" for j in range(len(R.region))])


def forward_proj_pnt(R0: PaperRegion, pnt: PNT, contacts: Mapping[str, HPolytope],
                     error: VelocityError) -> tuple[ForwardProjStep, ...]:
    """Iterate Forward-Proj over a :class:`~fmkernel.pnt.PNT` from free space (paper §6).

    Step i projects along ``pnt.velocities[i]`` onto the C-surface of ``pnt.new_contacts[i]``
    (the equality row of its polytope in ``contacts``), with p_{i+1} = dX_{i+1}.
    """
    if pnt.states[0]:
        raise InputError("the paper's R_0 is a free-space hyperrectangle: the PNT must start "
                         "in free space", field="pnt.states[0]",
                         fix="use the sound method (fmkernel.sound_proj) from a contact state")
    surfaces = [surface_row(contacts[c], c, R0.mode) for c in pnt.new_contacts]
    return forward_proj_chain(R0, pnt.velocities, surfaces, pnt.target_points()[1:], error)


def verify_forward(step: ForwardProjStep, undesired: Mapping[str, HPolytope], *,
                   certify: bool = False, backend: str | None = None) -> dict[str, LPResult]:
    """The paper's feasibility test (§6): one LP ``F_i ∩ H_j`` per undesired contact.

    A feasible result means the contact *might* occur according to the paper's F_i (which can
    miss reachable poses: see the module docstring).
    """
    F = forward_polytope(step)
    return {lab: F.intersect(H.to_mode(F.mode)).feasible(certify=certify, backend=backend)
            for lab, H in undesired.items()}


@dataclass(frozen=True, eq=False)
class PaperMiss:
    """A reachable pose outside the paper's F_i (float witness).

    Attributes
    ----------
    facet : face
        The exterior facet g whose plane Γ_g cuts the pose off.
    start : ndarray (n,)
        A start pose in R_i on the boundary of Γ_g's halfspace.
    velocity : ndarray (n,)
        A unit admissible velocity (tangent, angle ε(u) to v exactly, pose only).
    hit : ndarray (n,)
        Where the straight trajectory meets the new C-surface.
    excess : float
        Distance of ``hit`` beyond Γ_g (``(N_g · hit − D_g) / |N_g|``).
    """

    facet: Face
    start: np.ndarray
    velocity: np.ndarray
    hit: np.ndarray
    excess: float


def paper_misses(step: ForwardProjStep, error: VelocityError, *,
                 tol: float = 1e-9) -> tuple[PaperMiss, ...]:
    """Poses reachable under the velocity cone that the paper's F_i leaves out (DESIGN §6).

    For each bounding plane Γ_g (``N_g · X <= D_g``): the start pose maximizing ``N_g · x`` over
    R_i (one LP), and the admissible velocity maximizing ``N_g · w``,
    ``w* = cos ε v̂ + sin ε n̂`` with n̂ the unit projection of N_g onto the lateral tangent space
    (pose only, ⊥ v and the active normals) and ε = ε_v(n̂); the straight trajectory from there
    to the new C-surface ends beyond Γ_g exactly when the plane does not support the sweep.
    Computed in float; returns the misses larger than ``tol``.
    """
    R = step.start
    space = R.space
    Rp = region_polytope(R).to_mode(Mode.FLOAT)
    Nn = to_float(as_vector(step.region.surfaces[-1][0], R.mode))
    Dn = float(step.region.surfaces[-1][1])
    T = tangent_basis(space, [to_float(N) for N, _ in R.surfaces], Mode.FLOAT)
    vf = to_float(step.velocity)
    vf = T.T @ (T @ vf)
    vh = vf / np.linalg.norm(vf)
    out = []
    for g in step.exterior_facets:
        hs = step.region.faces[g].halfspace
        if hs is None:
            continue
        N, D = hs
        Nf, Df = to_float(N), float(D)
        nrm = float(np.linalg.norm(Nf))
        lat = T.T @ (T @ Nf)
        lat = lat - (lat @ vh) * vh
        if np.linalg.norm(lat) < 1e-14:
            continue
        nh = lat / np.linalg.norm(lat)
        eps = error.epsilon(nh[pose_indices(space)])
        w = math.cos(eps) * vh + math.sin(eps) * nh
        nw = float(Nn @ w)
        if abs(nw) < 1e-14 or nw * float(Nn @ vh) <= 0:
            continue                   # this velocity never reaches the new C-surface
        res = solve(Rp.to_lp(list(-Nf)))
        if res.status is not LPStatus.OPTIMAL or res.witness is None:
            continue
        x = np.asarray(res.witness, dtype=float)
        s_hit = (Dn - Nn @ x) / nw
        if s_hit < 0:
            continue
        y = x + s_hit * w
        excess = (Nf @ y - Df) / nrm
        if excess > tol:
            out.append(PaperMiss(g, x, w, y, float(excess)))
    return tuple(out)
