"""Ground truth for LEGAL (issue 4 acceptance): sampled perturbations of the ACTUAL parts.

For the 3-D box peg at the rim of the square hole and the planar peg in the slot (both critical
points), random perturbations (pose twist and tolerance values) are applied to hand-built
models of the parts (clearance- and tolerance-displaced, rigidly moved by the exp map), and
their overlap is decided by separating axes (``fmkernel.overlap``, itself checked on hand cases
below).  Every decided non-overlapping sample must lie in a LEGAL cell and every decided
overlapping one in none; a sample is *undecided* when some contact's linearized gap is within
the linearization error bound ``e(X)`` (derived below and checked against the hand-written
nonlinear gaps) or the overlap test's value is within 1e-9 of 0.

Error bound.  A moving point at ``r`` from the reference point moves to ``c + dx + R(δ) r``;
the linearization uses ``c + dx + r + δ × r``.  ``|R r − r − δ × r| <= |r| Σ_{k>=2} θ^k/k! =
|r| (e^θ − 1 − θ)`` with ``θ = |δ|``.  A vertex against a fixed (tolerance-displaced, exactly
linear) face: the gap error is at most that, ``η(ρ)``, ``ρ`` the largest lever arm of a contact
point.  A gap measured along a moving normal (edge–edge, a stationary vertex against a moving
edge or face): ``g = u · m̂`` with ``u`` first-order small; ``g − g_lin = (u − u_lin)·m̂ +
u_lin·(m̂ − m̂_0)``, ``|u_lin| <= |dx| + θ ρ + |Δq|`` (``Δq`` the tolerance displacement) and
``|m̂ − m̂_0| <= 2θ / (sin φ − θ)`` for edges at angle φ (here φ = 90°; for a rotated face
normal ``θ``); ``Δq`` includes the clearance (the contact point is on the clearance-free
models).  So ``e(X) = ρ (e^θ − 1 − θ) + (|dx| + θ ρ + |Δq|) · 2θ / (1 − θ)``.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from fmkernel.lattice import contact_lattice
from fmkernel.legal import build_legal, legal_at, reach
from fmkernel.numbers import Mode
from fmkernel.overlap import (
    ConvexPiece,
    box_piece,
    convex_piece,
    exp_map_batch,
    planar_rotation_batch,
    pose_pieces,
    signed_separation,
    union_separation,
)
from fmkernel.plan import Plan, contacts_at, load_assembly, load_plan, loads_plan

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
N_SAMPLES = 20_000
N_SNAPPED = 4_000


# ---------------------------------------------------------------------------------------------
# the overlap test on hand cases
# ---------------------------------------------------------------------------------------------

def test_overlap_unit_cubes_by_hand() -> None:
    a = box_piece([0, 0, 0], [1, 1, 1])
    for shift, s in ((1.5, 0.5), (1.0, 0.0), (0.75, -0.25)):
        b = box_piece([shift, 0, 0], [shift + 1, 1, 1])
        assert signed_separation(a, b)[0] == pytest.approx(s, abs=1e-12)
    # diagonal offset: separated by 0.5 along x (the best axis), although the corners are
    # sqrt(0.5² + 0.5²) apart
    b = box_piece([1.5, 1.5, 0], [2.5, 2.5, 1])
    assert signed_separation(a, b)[0] == pytest.approx(0.5, abs=1e-12)


def test_overlap_needs_the_edge_cross_axis() -> None:
    """Two cubes [-1,1]^3, one turned 45° about x (ridge along x at z = √2), the other 45° about
    y and lifted so its lower edge (along y) passes d above the ridge.  All 6 face normals
    overlap (by 1 − 1/√2 − ... > 0); only the cross axis x × y = z separates, by exactly d."""
    r2 = np.sqrt(2.0)
    cube = np.array(list(itertools.product([-1, 1], repeat=3)), float)
    for d in (0.1, -0.1):
        Ra = exp_map_batch(np.array([[np.pi / 4, 0, 0]]))[0]
        Rb = exp_map_batch(np.array([[0, np.pi / 4, 0]]))[0]
        a = convex_piece(cube @ Ra.T)
        b = convex_piece(cube @ Rb.T + [0, 0, 2 * r2 + d])
        s = signed_separation(a, b)[0]
        assert s == pytest.approx(d, abs=1e-9)
        faces_only = ConvexPiece(a.vertices, a.normals, np.zeros((0, 3)))
        assert signed_separation(faces_only, b)[0] < -0.2  # no face axis separates


def test_overlap_planar_and_union_by_hand() -> None:
    sq = box_piece([0, 0], [1, 1])
    tri = convex_piece([[2, 0], [3, 0], [2, 1]])
    assert signed_separation(sq, tri)[0] == pytest.approx(1.0)
    # square turned 45° about its centre (0.5, 0.5): half-diagonal √2/2, so it reaches
    # x = 0.5 + √2/2; a box starting at x = 1.3 is 1.3 − 1.2071 away
    R = planar_rotation_batch(np.array([np.pi / 4]))
    turned = pose_pieces([sq], R, np.zeros((1, 2)), np.array([0.5, 0.5]))[0]
    far = box_piece([1.3, -1], [2, 2])
    assert signed_separation(turned, far)[0] == pytest.approx(1.3 - 0.5 - np.sqrt(0.5))
    # a peg of width 2 in a slot of width 2.02 (three boxes): clearance 0.01 each side
    slot = [box_piece([-3, -3], [-1.01, 0]), box_piece([1.01, -3], [3, 0]),
            box_piece([-1.01, -3], [1.01, -2])]
    peg = box_piece([-1, -1], [1, 1])
    assert union_separation([peg], slot)[0] == pytest.approx(0.01)
    low = box_piece([-1, -2.5], [1, 0])
    assert union_separation([low], slot)[0] == pytest.approx(-0.5)


def test_exp_map_is_a_rotation_and_matches_rodrigues_by_hand() -> None:
    R = exp_map_batch(np.array([[0, 0, np.pi / 2], [1e-6, 0, 0], [0, 0, 0]]))
    assert np.allclose(R[0], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
    assert np.allclose(R[1], [[1, 0, 0], [0, np.cos(1e-6), -np.sin(1e-6)],
                              [0, np.sin(1e-6), np.cos(1e-6)]], atol=1e-15)
    assert np.allclose(R[2], np.eye(3))


# ---------------------------------------------------------------------------------------------
# the examples: hand-built actual parts and hand-written nonlinear gaps
# ---------------------------------------------------------------------------------------------

def _boxes(lo: np.ndarray, hi: np.ndarray) -> ConvexPiece:
    """A batch of axis-aligned boxes, lo/hi of shape (N, d)."""
    d = lo.shape[1]
    grid = np.array(list(itertools.product([0, 1], repeat=d)), float)
    verts = lo[:, None, :] + grid[None] * (hi - lo)[:, None, :]
    eye = np.eye(d)
    return ConvexPiece(verts, eye, eye if d == 3 else np.zeros((0, 2)))


class Example:
    """One critical point: contacts, LEGAL, and the actual-part model for sampling."""

    def __init__(self, plan: str, cp: str) -> None:
        self.init_plan(load_plan(EXAMPLES / plan), cp)

    def init_plan(self, plan: Plan, cp: str) -> None:
        self.plan = plan
        self.cp = cp
        self.primitive = contacts_at(self.plan, cp)
        self.legal = legal_at(self.plan, cp)
        self.space = self.plan.space()
        H = [c.polytope.lift(self.space) for c in self.legal.contacts]
        self.A = np.array([np.asarray(h.A_eq[0], float) for h in H])
        self.b = np.array([float(h.b_eq[0]) for h in H])

    def lin_gaps(self, X: np.ndarray) -> np.ndarray:
        """Linearized gaps in length units (rows scaled to a unit translation part)."""
        nt = 2 if self.plan.planar else 3
        scale = np.linalg.norm(self.A[:, :nt], axis=1)
        return (X @ self.A.T - self.b) / scale

    def in_legal(self, X: np.ndarray) -> np.ndarray:
        out = np.zeros(X.shape[0], bool)
        for cell in self.legal.cells:
            P = cell.polytope.lift(self.space).to_mode(Mode.FLOAT)
            ok = np.all(X @ np.asarray(P.A_ub, float).T <= np.asarray(P.b_ub, float) + 1e-12,
                        axis=1)
            lo, hi = self.space.bounds(Mode.FLOAT)
            for j in range(self.space.dim):
                if lo[j] is not None:
                    ok &= X[:, j] >= lo[j] - 1e-12
                if hi[j] is not None:
                    ok &= X[:, j] <= hi[j] + 1e-12
            out |= ok
        return out


class BoxRim(Example):
    """examples/box_peg_rim.toml at "rim": peg [-2,8]²×[0,20], walls at ±(5.05 − τ)."""

    c = np.array([3.0, 3.0, 0.0])

    def __init__(self) -> None:
        super().__init__("box_peg_rim.toml", "rim")
        peg = box_piece([-2, -2, 0], [8, 8, 20])
        self.peg = peg
        # hand contacts: (kind, moving point(s)) -> nonlinear gap
        self.vertices = [np.array(v, float) for v in ((8, -2, 0), (8, 8, 0), (-2, 8, 0))]
        self.rho = float(max(np.linalg.norm(v - self.c) for v in self.vertices))

    def rigid(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return exp_map_batch(X[:, 3:6]), X[:, 0:3]

    def move(self, p: np.ndarray, X: np.ndarray) -> np.ndarray:
        R, t = self.rigid(X)
        return self.c + t + np.einsum("nij,j->ni", R, p - self.c)

    def separation(self, X: np.ndarray) -> np.ndarray:
        n = X.shape[0]
        wx, wy = 5.05 - X[:, 6], 5.05 - X[:, 7]
        o = np.ones(n)
        blk = [_boxes(np.c_[wx, -20 * o, -20 * o], np.c_[20 * o, 20 * o, 0 * o]),
               _boxes(np.c_[-20 * o, -20 * o, -20 * o], np.c_[-wx, 20 * o, 0 * o]),
               _boxes(np.c_[-wx, wy, -20 * o], np.c_[wx, 20 * o, 0 * o]),
               _boxes(np.c_[-wx, -20 * o, -20 * o], np.c_[wx, -wy, 0 * o])]
        R, t = self.rigid(X)
        peg = pose_pieces([self.peg], R, t, self.c)
        return union_separation(peg, blk)

    def true_gaps(self, X: np.ndarray) -> dict[str, np.ndarray]:
        """Nonlinear gap per contact id (matched by the moving feature's geometry)."""
        out: dict[str, np.ndarray] = {}
        R, _ = self.rigid(X)
        for pc in self.primitive:
            mv = pc.features["moving"]
            if pc.type == "vertex_face":
                v = np.asarray(mv["position"], float)
                assert any(np.allclose(v, w) for w in self.vertices)
                out[pc.id] = self.move(v, X)[:, 2]          # the rim face is z = 0
            else:
                assert pc.type == "edge_edge"
                p0, p1 = np.asarray(mv["p0"], float), np.asarray(mv["p1"], float)
                d1 = np.einsum("nij,j->ni", R, p1 - p0)
                q1 = self.move(p0, X)
                if abs(p1[0] - p0[0]) < 1e-12:      # peg edge along y at x = -2: rim y = wy
                    d2, q2 = np.array([1.0, 0, 0]), np.c_[0 * X[:, 0], 5.05 - X[:, 7], 0 * X[:, 0]]
                else:                                # peg edge along x at y = -2: rim x = wx
                    d2, q2 = np.array([0, 1.0, 0]), np.c_[5.05 - X[:, 6], 0 * X[:, 0], 0 * X[:, 0]]
                m = np.cross(d1, d2)
                m = m * np.sign(m[:, 2:3]) / np.linalg.norm(m, axis=1, keepdims=True)
                out[pc.id] = np.einsum("ni,ni->n", q1 - q2, m)
        return out

    def extent_margin(self, X: np.ndarray) -> dict[str, np.ndarray]:
        """Distance (length units) of each contact point inside its features' extent: the rim
        vertices are >= 3 mm inside the rim face and the crossings >= 2.95 mm inside both
        edges, while the samples move points by < 0.1 mm."""
        return {pc.id: np.full(X.shape[0], 2.8) for pc in self.primitive}

    def bound(self, X: np.ndarray) -> np.ndarray:
        th = np.linalg.norm(X[:, 3:6], axis=1)
        dq = 0.05 + np.abs(X[:, 6:8]).max(axis=1)       # clearance + tolerance
        lever = np.linalg.norm(X[:, 0:3], axis=1) + th * self.rho + dq
        return self.rho * (np.expm1(th) - th) + lever * 2 * th / (1 - th)

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return np.c_[rng.uniform(-0.02, 0.02, (n, 3)), rng.uniform(-0.002, 0.002, (n, 3)),
                     rng.uniform(-0.02, 0.02, (n, 2))]

    pose_cols = slice(0, 6)


class BoxWalls(BoxRim):
    """examples/box_peg_rim_walls.toml at "inrim": the clearance-free 10 mm peg half-way into
    the 10 mm hole, peg [-5,5]²×[-5,15] (reference point c = (0, 0, −5)), walls at ±(5.05 − τ).

    Every contact lies 0.05 − τ from the critical pose (the case the old neighbourhood radius
    0.005 never reached).  Samples cover the whole neighbourhood box r = 0.1, |δ| <= r/ℓ =
    0.0141 (translations ±0.09, rotations ±0.004).  The hand gaps: a base vertex against a wall
    ``x = ∓w`` (outward normal ±e) is ``±p·e + w``; a vertical peg edge against the rim edge of
    that wall (at ``z = 0``, along the other axis) is the distance along ``m = d1 × d2``
    oriented into the hole.  Extent margins: a base vertex is inside its wall face by ``w' −
    |p'|`` (``p'`` its coordinate along the wall, ``w'`` the other walls' position; 5 from the
    face's bottom and top), a crossing inside the rim edge by ``w' − |u|`` (``u`` its
    parameter along the edge) and inside the peg edge by ``min(t, 20 − t)``."""

    c = np.array([0.0, 0.0, -5.0])
    snap_fraction = 0.12     # of 16 contacts: most larger sets need opposite walls
    min_decided = 0.7        # 16 contacts, each with its band e(X)

    def __init__(self) -> None:
        Example.__init__(self, "box_peg_rim_walls.toml", "inrim")
        self.peg = box_piece([-5, -5, -5], [5, 5, 15])
        pts = [np.array([sx * 5, sy * 5, z], float) for sx in (-1, 1) for sy in (-1, 1)
               for z in (-5, 0)]
        self.rho = float(max(np.linalg.norm(p - self.c) for p in pts))

    def _walls(self, X: np.ndarray) -> np.ndarray:
        return np.c_[5.05 - X[:, 6], 5.05 - X[:, 7]]          # (N, 2): w_x, w_y

    def _edge_pair(self, pc, X: np.ndarray):
        """Moved peg edge (q1, d1), rim edge (q2, d2), its axis k (wall normal axis) and
        the unit normal m into the hole."""
        R, _ = self.rigid(X)
        w = self._walls(X)
        mv, st = pc.features["moving"], pc.features["stationary"]
        p0, p1 = np.asarray(mv["p0"], float), np.asarray(mv["p1"], float)
        s0, s1 = np.asarray(st["p0"], float), np.asarray(st["p1"], float)
        k = 0 if abs(s1[0] - s0[0]) < 1e-12 else 1             # rim edge at x = ±w_x or y = ±w_y
        sign = float(np.sign(s0[k]))
        q2 = np.zeros((X.shape[0], 3))
        q2[:, k] = sign * w[:, k]
        d2 = np.zeros(3)
        d2[1 - k] = 1.0
        d1 = np.einsum("nij,j->ni", R, p1 - p0) / np.linalg.norm(p1 - p0)
        q1 = self.move(p0, X)
        m = np.cross(d1, d2)
        m = m * np.sign(-sign * m[:, k:k + 1]) / np.linalg.norm(m, axis=1, keepdims=True)
        return q1, d1, q2, d2, k, m

    def true_gaps(self, X: np.ndarray) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        w = self._walls(X)
        for pc in self.primitive:
            if pc.type == "vertex_face":
                p = self.move(np.asarray(pc.features["moving"]["position"], float), X)
                n = np.asarray(pc.features["stationary"]["normal"], float)
                k = int(np.argmax(np.abs(n)))
                out[pc.id] = n[k] * p[:, k] + w[:, k]
            else:
                assert pc.type == "edge_edge"
                q1, _, q2, _, _, m = self._edge_pair(pc, X)
                out[pc.id] = np.einsum("ni,ni->n", q1 - q2, m)
        return out

    def extent_margin(self, X: np.ndarray) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        w = self._walls(X)
        for pc in self.primitive:
            if pc.type == "vertex_face":
                p = self.move(np.asarray(pc.features["moving"]["position"], float), X)
                n = np.asarray(pc.features["stationary"]["normal"], float)
                j = 1 - int(np.argmax(np.abs(n)))
                out[pc.id] = np.minimum(w[:, j] - np.abs(p[:, j]),
                                        np.minimum(-p[:, 2], p[:, 2] + 20))
            else:
                q1, d1, q2, d2, k, _ = self._edge_pair(pc, X)
                # closest points q1 + t d1, q2 + u d2 of the two lines (d2 a unit axis)
                r = q1 - q2
                b = d1 @ d2
                e = r @ d2
                f = np.einsum("ni,ni->n", d1, r)
                den = 1 - b ** 2
                t = (b * e - f) / den
                u = (e - b * f) / den
                out[pc.id] = np.minimum(w[:, 1 - k] - np.abs(u), np.minimum(t, 20 - t))
        return out

    # bound(): BoxRim's (same lever, clearance 0.05 and tolerance columns)

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return np.c_[rng.uniform(-0.09, 0.09, (n, 3)), rng.uniform(-0.004, 0.004, (n, 3)),
                     rng.uniform(-0.02, 0.02, (n, 2))]


CENTRES = {"rim": (0.5, 0.0), "inside": (0.0, -0.75), "mouth": (0.0, 0.0), "bottom": (0.0, -2.0)}
EXTRA = {"mouth": "at = 2", "bottom": "pose = {translation = [0, -2]}"}


class PlanarSlot(Example):
    """examples/planar_peg_slot.toml: peg 2×2, slot walls at ±(1.01 − τ_w), x–z plane.

    ``mouth`` is an extra critical point (trajectory parameter 2: the peg on the slot axis with
    its bottom corners on the rim corners, the paper's fig. 3b): LEGAL is a union there.
    ``bottom``: the peg on the slot bottom (concave corners: intersected) with its top corners
    on the rim corners, where "above the rim" cannot clear a top corner (the peg's side runs
    down the wall): that plane is idle."""

    def __init__(self, cp: str) -> None:
        if cp in EXTRA:
            text = (EXAMPLES / "planar_peg_slot.toml").read_text().replace(
                'id = "inside"\nat = 2.5', f'id = "{cp}"\n{EXTRA[cp]}')
            # at "bottom" the automatic neighbourhood reaches the walls (r = 0.05, see
            # test_bottom_groups_by_hand); the extent-slack rule alone gave 0.002
            self.init_plan(loads_plan(text, source=cp, base_dir=EXAMPLES), cp)
        else:
            super().__init__("planar_peg_slot.toml", cp)
        self.c = np.array(CENTRES[cp])
        self.peg = box_piece(self.c + np.array([-1, 0]), self.c + np.array([1, 2]))
        pts = [self.c + np.array([1, 0]), self.c + np.array([-1, 0]), np.array([1.0, 0.0]),
               np.array([-1.0, 0.0])]
        self.rho = float(max(np.linalg.norm(p - self.c) for p in pts))

    def rigid(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return planar_rotation_batch(X[:, 2]), X[:, 0:2]

    def move(self, p: np.ndarray, X: np.ndarray) -> np.ndarray:
        R, t = self.rigid(X)
        return self.c + t + np.einsum("nij,j->ni", R, p - self.c)

    def separation(self, X: np.ndarray) -> np.ndarray:
        n = X.shape[0]
        w = 1.01 - X[:, 3]
        o = np.ones(n)
        slot = [_boxes(np.c_[-3 * o, -3 * o], np.c_[-w, 0 * o]),
                _boxes(np.c_[w, -3 * o], np.c_[3 * o, 0 * o]),
                _boxes(np.c_[-w, -3 * o], np.c_[w, -2 * o])]
        R, t = self.rigid(X)
        return union_separation(pose_pieces([self.peg], R, t, self.c), slot)

    def true_gaps(self, X: np.ndarray) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        R, _ = self.rigid(X)
        w = 1.01 - X[:, 3]
        for pc in self.primitive:
            if pc.type == "vertex_edge":     # a peg corner against the rim (z = 0) or a wall
                v = np.asarray(pc.features["moving"]["position"], float)[[0, 2]]
                p = self.move(v, X)
                nrm = np.asarray(pc.features["stationary"]["normal"], float)[[0, 2]]
                if abs(nrm[1]) > 0.5:     # rim (z = 0) or slot bottom (z = -2), normal +z
                    z0 = float(np.asarray(pc.features["stationary"]["p0"], float)[2])
                    out[pc.id] = p[:, 1] - z0
                else:                                           # wall x = ∓w, normal ±x
                    out[pc.id] = nrm[0] * p[:, 0] + w
            else:                             # a slot mouth corner against a peg edge
                assert pc.type == "edge_vertex"
                q0 = np.asarray(pc.features["stationary"]["position"], float)[[0, 2]]
                q = np.c_[np.sign(q0[0]) * w, 0 * w]
                e = pc.features["moving"]
                p0 = np.asarray(e["p0"], float)[[0, 2]]
                nrm = np.asarray(e["normal"], float)[[0, 2]]   # outward normal of the peg edge
                out[pc.id] = np.einsum("ni,ni->n", q - self.move(p0, X),
                                       np.einsum("nij,j->ni", R, nrm))
        return out

    def extent_margin(self, X: np.ndarray) -> dict[str, np.ndarray]:
        """Signed distance (length units) of each contact point inside its segment: the vertex
        projected on the (displaced or moved) edge, positive between its ends."""
        w = 1.01 - X[:, 3]
        out: dict[str, np.ndarray] = {}

        def moved_x(p: np.ndarray) -> np.ndarray:      # slot points at |x| = 1 move to ±w
            x = np.where(abs(abs(p[0]) - 1) < 1e-12, np.sign(p[0]) * w, p[0] + 0 * w)
            return np.c_[x, p[1] + 0 * w]

        for pc in self.primitive:
            if pc.type == "vertex_edge":
                st = pc.features["stationary"]
                a = moved_x(np.asarray(st["p0"], float)[[0, 2]])
                b = moved_x(np.asarray(st["p1"], float)[[0, 2]])
                v = self.move(np.asarray(pc.features["moving"]["position"], float)[[0, 2]], X)
            else:
                mv = pc.features["moving"]
                a = self.move(np.asarray(mv["p0"], float)[[0, 2]], X)
                b = self.move(np.asarray(mv["p1"], float)[[0, 2]], X)
                v = moved_x(np.asarray(pc.features["stationary"]["position"], float)[[0, 2]])
            d = b - a
            length = np.linalg.norm(d, axis=1)
            t = np.einsum("ni,ni->n", v - a, d) / length
            out[pc.id] = np.minimum(t, length - t)
        return out

    def bound(self, X: np.ndarray) -> np.ndarray:
        th = np.abs(X[:, 2])
        lever = np.linalg.norm(X[:, 0:2], axis=1) + th * self.rho + 0.01 + np.abs(X[:, 3])
        return self.rho * (np.expm1(th) - th) + lever * 2 * th / (1 - th)

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return np.c_[rng.uniform(-0.01, 0.01, (n, 2)), rng.uniform(-0.005, 0.005, (n, 1)),
                     rng.uniform(-0.005, 0.005, (n, 1))]

    pose_cols = slice(0, 3)


_CACHE: dict[str, BoxRim | PlanarSlot] = {}


def example(name: str) -> BoxRim | PlanarSlot:
    if name not in _CACHE:
        _CACHE[name] = (BoxRim() if name == "box-rim" else BoxWalls() if name == "box-walls"
                        else PlanarSlot(name.split("-")[1]))
    return _CACHE[name]


NAMES = ["box-rim", "slot-rim", "slot-inside"]
ALL = [*NAMES, "slot-mouth", "slot-bottom", "box-walls"]


def test_mouth_legal_is_a_union_of_the_four_rim_assignments() -> None:
    """Fig. 3b: each bottom corner is either above its rim or beside its wall (the peg corner
    and the rim corner seen from both parts give the same two planes: one group per corner)."""
    ex = example("slot-mouth")
    assert sorted(len(g.axes) for g in ex.legal.groups) == [2, 2]
    assert len(ex.legal.contacts) == 8
    assigned = {frozenset(lab.split(" separated")[0] for lab in c.polytope.labels_ub
                          if "convex edge" in lab) for c in ex.legal.cells}
    assert len(assigned) == 4


@pytest.mark.parametrize("name", ALL)
def test_error_bound_holds_on_the_nonlinear_gaps(name: str) -> None:
    ex = example(name)
    X = ex.sample(np.random.default_rng(1), 5000)
    g_lin = ex.lin_gaps(X)
    e = ex.bound(X)
    true = ex.true_gaps(X)
    assert len(true) == len(ex.legal.contacts)
    for k, c in enumerate(ex.legal.contacts):
        err = np.abs(true[c.id] - g_lin[:, k])
        assert np.all(err <= e + 1e-12), (c.id, float(np.max(err - e)))
    # and the bound is not vacuous: the linearization error is a visible fraction of it
    assert max(float(np.max(np.abs(true[c.id] - g_lin[:, k]) / np.maximum(e, 1e-30)))
               for k, c in enumerate(ex.legal.contacts)) > 0.05


@pytest.mark.parametrize("name", ALL)
def test_sampled_poses_against_legal(name: str) -> None:
    ex = example(name)
    X = ex.sample(np.random.default_rng(2026), N_SAMPLES)
    s = ex.separation(X)
    e = ex.bound(X)
    near = np.any(np.abs(ex.lin_gaps(X)) <= e[:, None], axis=1) | (np.abs(s) <= 1e-9)
    decided = ~near
    legal = ex.in_legal(X)
    free = s > 0
    bad_free = decided & free & ~legal
    bad_overlap = decided & ~free & legal
    print(f"\n{name}: {N_SAMPLES} samples, decided {decided.sum()} (free {(decided & free).sum()},"
          f" overlapping {(decided & ~free).sum()}), undecided {near.sum()}, mismatches "
          f"{bad_free.sum() + bad_overlap.sum()}")
    assert bad_free.sum() == 0, X[bad_free][:3]
    assert bad_overlap.sum() == 0, X[bad_overlap][:3]
    assert decided.sum() >= getattr(ex, "min_decided", 0.85) * N_SAMPLES
    assert (decided & free).sum() >= 500 and (decided & ~free).sum() >= 500


def test_bottom_groups_by_hand() -> None:
    """At the slot bottom the bottom corners sit in concave corners (each contact alone) and
    each top corner V1 at the mouth corner V3 has one usable plane, the wall (V1 beside it, V3
    beside the peg's side); "V1 above the rim" and "V3 above the peg's top" are idle."""
    ex = example("slot-bottom")
    # the neighbourhood by hand: a bottom corner on a wall, gap dx − τ_w + 0.01, is up to
    # 0.015 away (|τ_w| <= 0.005; weight 1); a top corner on a wall, dx − 2 dθ − τ_w + 0.01,
    # weighs 1 + 2/ℓ = 2 (ℓ = 2): 0.0075.  Twice 0.015, rounded up: r = 0.05
    assert ex.legal.arm == 2.0 and ex.legal.radius == 0.05
    assert max(reach(ex.legal.contacts, ex.space)) == pytest.approx(0.015, rel=1e-12)
    ids = [c.id for c in ex.legal.contacts]
    by = {tuple(tuple(ids[i] for i in ax) for ax in g.axes): tuple(ids[i] for i in g.idle)
          for g in ex.legal.groups}
    assert by[(("P4", "P9"),)] == ("P3", "P10")
    assert by[(("P7", "P12"),)] == ("P8", "P11")
    for alone in ("P1", "P2", "P5", "P6"):
        assert by[((alone,),)] == ()


def test_the_comparison_catches_a_wrong_legal() -> None:
    """The same comparison with LEGAL built without the vertex contact P1 finds overlapping
    samples inside it: the test can fail."""
    ex = example("box-rim")
    X = ex.sample(np.random.default_rng(5), 5000)
    s = ex.separation(X)
    decided = ~(np.any(np.abs(ex.lin_gaps(X)) <= ex.bound(X)[:, None], axis=1)
                | (np.abs(s) <= 1e-9))
    wrong = build_legal(ex.primitive[1:], ex.space)
    saved = ex.legal
    try:
        ex.legal = wrong
        bad = decided & (s < 0) & ex.in_legal(X)
    finally:
        ex.legal = saved
    assert bad.sum() > 50


def _observed(ex: BoxRim | PlanarSlot) -> tuple[set[frozenset[str]], set[frozenset[str]], int]:
    """Samples snapped onto random sets S of linearized C-surfaces (pose columns only): the
    contacts whose TRUE gap is within the band and whose contact point is inside its features'
    extent are observed touching.  Returns the touching sets of non-overlapping samples, those
    that are exactly S with every other contact clear by more than the band, and the number
    of samples undecided at a feature end."""
    rng = np.random.default_rng(7)
    X = ex.sample(rng, N_SNAPPED)
    ids = [c.id for c in ex.legal.contacts]
    masks = rng.random((N_SNAPPED, len(ids))) < getattr(ex, "snap_fraction", 0.5)
    pc = ex.pose_cols
    for k in range(N_SNAPPED):
        S = np.flatnonzero(masks[k])
        if S.size:
            A = ex.A[S][:, pc]
            r = ex.A[S] @ X[k] - ex.b[S]
            X[k, pc] -= np.linalg.lstsq(A, r, rcond=None)[0]
    s = ex.separation(X)
    e = ex.bound(X)
    true = ex.true_gaps(X)
    margin = ex.extent_margin(X)
    G = np.stack([true[i] for i in ids], axis=1)
    M = np.stack([margin[i] for i in ids], axis=1)
    observed: set[frozenset[str]] = set()
    observed_exact: set[frozenset[str]] = set()
    ambiguous = 0
    for k in range(N_SNAPPED):
        w = e[k] + 1e-12
        if s[k] < -2 * w or np.any((G[k] < -w) & (M[k] > 0)):
            continue                                  # overlapping: not a touching pose
        on = np.abs(G[k]) <= w                        # on the C-surface, up to the band
        if np.any(on & (np.abs(M[k]) <= 2 * w)):      # at an end of a feature: undecided
            ambiguous += 1
            continue
        made = on & (M[k] > 0)
        T = frozenset(ids[i] for i in np.flatnonzero(made))
        observed.add(T)
        snapped = frozenset(ids[i] for i in np.flatnonzero(masks[k]))
        if T == snapped and np.all((np.abs(G[k]) > w) | made):
            observed_exact.add(T)
    return observed, observed_exact, ambiguous


@pytest.mark.parametrize("name", ALL)
def test_observed_touching_sets_are_lattice_states(name: str) -> None:
    """A non-overlapping snapped sample's touching set must be a valid state, and exact when
    it is S and every other contact is clear by more than the band (:func:`_observed`)."""
    ex = example(name)
    lat = contact_lattice(list(ex.legal.contacts), list(ex.legal.cells), dimensions=False)
    valid = {s.key for s in lat.states if s.valid}
    exact = {s.key for s in lat.contact_states}
    observed, observed_exact, ambiguous = _observed(ex)
    print(f"\n{name}: observed touching sets {len(observed)} (exactly: {len(observed_exact)}),"
          f" lattice valid {len(valid)}, exact {len(exact)}; {ambiguous} samples at a feature "
          "end (undecided)")
    assert observed <= valid, observed - valid
    assert observed_exact <= exact, observed_exact - exact
    assert len(observed) >= min(4, len(valid))


def test_walls_contacts_are_states_where_the_actual_parts_touch() -> None:
    """The 10 mm peg in the hole with receding walls: the sampled actual parts touch the walls
    and rim edges (every contact, alone and in sets — a whole side on its wall among them) and
    each touching set is a state of the lattice with the automatic radius 0.1.  With the old
    radius 0.005 the same comparison fails (only {} is valid) and decided free samples fall
    outside LEGAL: the test can fail."""
    ex = example("box-walls")
    assert ex.legal.radius == 0.1
    observed, observed_exact, _ = _observed(ex)
    ids = {c.id for c in ex.legal.contacts}
    assert set().union(*observed) == ids                      # every contact seen touching
    assert frozenset(["P1", "P3", "P9", "P11"]) in observed   # the x- side on its wall
    assert sum(len(T) >= 3 for T in observed_exact) >= 3
    saved = ex.legal
    try:
        ex.legal = build_legal(ex.primitive, ex.space, radius=0.005,
                               parts=_parts(ex.plan, ex.cp))
        lat = contact_lattice(list(ex.legal.contacts), list(ex.legal.cells), dimensions=False)
        assert {s.key for s in lat.states if s.valid} == {frozenset()}
        assert not observed <= {frozenset()}
        X = ex.sample(np.random.default_rng(2026), 5000)
        s = ex.separation(X)
        decided = ~(np.any(np.abs(ex.lin_gaps(X)) <= ex.bound(X)[:, None], axis=1)
                    | (np.abs(s) <= 1e-9))
        assert (decided & (s > 0) & ~ex.in_legal(X)).sum() > 100
    finally:
        ex.legal = saved


def _parts(plan: Plan, cp: str) -> tuple[object, object]:
    asm = load_assembly(plan)
    return asm.moving_at(asm.critical_point(cp).pose), asm.stationary
