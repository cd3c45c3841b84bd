"""Derived linearizations against central finite differences of the NONLINEAR functions.

For every built-in gap and extent function, on 200 random geometries each: the sympy-derived
first-order row agrees with a central difference of the nonlinear function (which contains the
finite exp-map / planar rotation), and the linearization error ``g(h d) − g(0) − h row·d``
shrinks quadratically (halving h divides it by ~4).
"""

from __future__ import annotations

import zlib
from fractions import Fraction
from typing import Any

import fmkernel_plugins.contacts_builtin as cb
import numpy as np
import pytest
import sympy as sp
from scipy.spatial.transform import Rotation

from fmkernel.contacts import (
    SymbolicFunction,
    compile_function,
    evaluate_linearization,
    exp_map,
    linearize,
)
from fmkernel.numbers import Mode

FUNCTIONS = [
    cb.VERTEX_FACE_GAP, cb.FACE_VERTEX_GAP, cb.EDGE_EDGE_GAP, cb.PARALLEL_EDGE_EDGE_GAP,
    cb.VERTEX_EDGE_GAP, cb.EDGE_VERTEX_GAP, cb.VERTEX_INSIDE_PLANE,
    cb.VERTEX_INSIDE_MOVING_PLANE, cb.SEGMENT_S1, cb.SEGMENT_S2, cb.PARALLEL_OVERLAP,
    cb.PLANAR_ON_SEGMENT, cb.PLANAR_ON_MOVING_SEGMENT,
]
N_GEOMETRIES = 200


def random_params(fn: SymbolicFunction, rng: np.random.Generator) -> dict[str, object]:
    while True:
        out = _draw(fn, rng)
        if "e1" not in out:
            return out
        e1, e2 = out["e1"], out["e2"]
        # keep the closest-point problem well conditioned (edges not nearly parallel)
        if np.linalg.norm(np.cross(e1, e2)) > 0.3 * np.linalg.norm(e1) * np.linalg.norm(e2):
            return out


def _draw(fn: SymbolicFunction, rng: np.random.Generator) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, size in fn.parameters:
        if size == 1:
            out[name] = float(rng.choice([-1.0, 1.0])) if name == "k" else float(rng.normal())
        else:
            v = rng.normal(size=size)
            if name in ("n", "u"):
                v = v / np.linalg.norm(v)
            out[name] = v
    return out


def split_errors(fn: SymbolicFunction, flat: np.ndarray) -> dict[str, np.ndarray]:
    out, k = {}, 0
    for name, size in fn.errors:
        out[name] = flat[k:k + size]
        k += size
    return out


@pytest.mark.parametrize("fn", FUNCTIONS, ids=lambda f: f.name)
def test_linearization_matches_central_differences_and_is_second_order(fn):
    rng = np.random.default_rng(zlib.crc32(fn.name.encode()))
    lin = linearize(fn)
    g = compile_function(fn)
    npose = len(lin.pose)
    nerr = len(lin.errors)
    quadratic = 0
    for _ in range(N_GEOMETRIES):
        params = random_params(fn, rng)
        value, gp, ge = evaluate_linearization(lin, params, Mode.FLOAT)
        d = rng.normal(size=npose + nerr)
        d /= np.linalg.norm(d)
        slope = float(gp @ d[:npose] + ge @ d[npose:])

        def at(h, d=d, params=params):
            return g(h * d[:npose], params, split_errors(fn, h * d[npose:]))

        assert at(0.0) == pytest.approx(float(value), abs=1e-12, rel=1e-12)
        h = 1e-4
        fd = (at(h) - at(-h)) / (2 * h)
        scale = 1.0 + abs(float(value)) + float(np.abs(gp).sum() + np.abs(ge).sum())
        assert abs(fd - slope) <= 1e-6 * scale, (fn.name, params, d, fd, slope)
        # second order: e(h) = |g(h d) - g(0) - h slope| ~ C h^2
        # (h small enough that the cubic term is negligible wherever the curvature is not tiny)
        h1 = 1e-4
        e1 = abs(at(h1) - float(value) - h1 * slope)
        e2 = abs(at(h1 / 2) - float(value) - h1 / 2 * slope)
        if e1 > 1e-3 * h1**2 * scale:
            quadratic += 1
            assert 3.5 <= e1 / e2 <= 4.5, (fn.name, e1, e2)
    # the functions are genuinely nonlinear (rotation, rational segment parameters): the ratio
    # test must have run on most geometries
    assert quadratic >= 0.6 * N_GEOMETRIES


def test_exp_map_is_the_finite_rotation():
    rng = np.random.default_rng(7)
    w = sp.Matrix(sp.symbols("a b c", real=True))
    R = sp.lambdify(list(w), exp_map(w), modules=[{"ExpA": lambda s: np.sinc(np.sqrt(s) / np.pi),
                                                   "ExpB": lambda s: (1 - np.cos(np.sqrt(s))) / s},
                                                  "numpy"])
    for _ in range(50):
        v = rng.normal(size=3)
        ref = Rotation.from_rotvec(v).as_matrix()
        assert np.allclose(np.array(R(*v), dtype=float), ref, atol=1e-12)


@pytest.mark.parametrize("fn", [cb.VERTEX_FACE_GAP, cb.EDGE_EDGE_GAP, cb.SEGMENT_S1,
                                cb.VERTEX_INSIDE_MOVING_PLANE, cb.EDGE_VERTEX_GAP],
                         ids=lambda f: f.name)
def test_exact_evaluation_agrees_with_float_on_rational_geometry(fn):
    rng = np.random.default_rng(11)
    lin = linearize(fn)
    for _ in range(20):
        params_q: dict[str, object] = {}
        for name, size in fn.parameters:
            vals = [Fraction(int(rng.integers(-50, 50)), int(rng.integers(1, 20)))
                    for _ in range(size)]
            if name == "k":
                vals = [Fraction(int(rng.choice([-1, 1])))]
            params_q[name] = vals[0] if size == 1 else vals
        v_q, gp_q, ge_q = evaluate_linearization(lin, params_q, Mode.EXACT)
        assert all(isinstance(x, Fraction) for x in (v_q, *gp_q, *ge_q))
        params_f = {k: (float(v) if not isinstance(v, list) else [float(c) for c in v])
                    for k, v in params_q.items()}
        v_f, gp_f, ge_f = evaluate_linearization(lin, params_f, Mode.FLOAT)
        ex = np.array([float(x) for x in (v_q, *gp_q, *ge_q)])
        fl = np.concatenate([[v_f], gp_f, ge_f])
        assert np.allclose(ex, fl, rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------------------------------------------
# whole contacts (type binding + kernel) against gaps written independently with scipy rotations
# ------------------------------------------------------------------------------------------------

def _frame(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
    a /= np.linalg.norm(a)
    return a, np.cross(n, a)


def _central(fun, X: np.ndarray, h: float = 1e-6) -> float:
    return (fun(h * X) - fun(-h * X)) / (2 * h)


def _rot(w: np.ndarray) -> np.ndarray:
    return Rotation.from_rotvec(w).as_matrix()



def _space_t2():
    from fmkernel.space import Space, Variable
    return Space.pose().extend([Variable("t1", kind="tolerance"), Variable("t2", kind="tolerance")])


def test_vertex_face_and_face_vertex_contacts_on_random_geometry():
    from fmkernel.contacts import ContactGeometry, linearize_contact
    rng = np.random.default_rng(21)
    space = _space_t2()
    for _ in range(N_GEOMETRIES):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        a, b = _frame(n)
        F0 = rng.normal(size=3)
        loop = np.array([F0 + 2 * (sx * a + sy * b) for sx, sy in ((-1, -1), (1, -1), (1, 1),
                                                                   (-1, 1))])
        V = F0 + rng.uniform(-1, 1) * a + rng.uniform(-1, 1) * b
        p = rng.normal(size=3)
        M = rng.normal(size=(3, 2))
        m = rng.normal(size=2)
        face = {"name": "F", "kind": "face", "normal": n, "point": loop[0], "loops": [loop]}
        vert = {"name": "V", "kind": "vertex", "position": V}
        disp = {"V": M, "F": m}
        [c] = linearize_contact(cb.VertexFace(), ContactGeometry(vert, face, p), space=space,
                                displacements=disp)

        def g_vf(x, p=p, V=V, M=M, m=m, n=n, F=loop[0]):
            # moving vertex p + r + M τ goes to p + dx + R(δx)(r + M τ); face offset m·τ along n
            Vx = p + x[:3] + _rot(x[3:6]) @ (V - p + M @ x[6:])
            return float((Vx - F - (m @ x[6:]) * n) @ n)

        [d] = linearize_contact(cb.FaceVertex(), ContactGeometry(face, vert, p), space=space,
                                displacements=disp)

        def g_fv(x, p=p, V=V, M=M, m=m, n=n, F=loop[0]):
            R = _rot(x[3:6])
            Fx = p + x[:3] + R @ (F - p + (m @ x[6:]) * n)
            return float((V + M @ x[6:] - Fx) @ (R @ n))

        for _k in range(3):
            X = rng.normal(size=8)
            assert float(c.row @ X) == pytest.approx(_central(g_vf, X), rel=1e-6, abs=1e-7)
            assert float(d.row @ X) == pytest.approx(_central(g_fv, X), rel=1e-6, abs=1e-7)
        assert c.rhs == pytest.approx(-g_vf(np.zeros(8)), abs=1e-12)
        assert d.rhs == pytest.approx(-g_fv(np.zeros(8)), abs=1e-12)


def test_edge_edge_contacts_on_random_geometry():
    from fmkernel.contacts import ContactGeometry, linearize_contact
    rng = np.random.default_rng(22)
    space = _space_t2()
    done = 0
    while done < N_GEOMETRIES:
        q = rng.normal(size=3)
        d1, d2 = rng.normal(size=3), rng.normal(size=3)
        u = np.cross(d1, d2)
        if np.linalg.norm(u) < 0.3 * np.linalg.norm(d1) * np.linalg.norm(d2):
            continue
        un = u / np.linalg.norm(u)
        side = rng.choice([-1.0, 1.0])  # which side of the common normal the stationary part is
        s1, s2 = rng.uniform(0.2, 0.8, size=2)
        E1 = {"name": "E1", "kind": "edge", "p0": q - s1 * d1, "p1": q + (1 - s1) * d1,
              "face_normals": [-side * un + 0.3 * d1, -side * un - 0.2 * d1]}
        E2 = {"name": "E2", "kind": "edge", "p0": q - s2 * d2, "p1": q + (1 - s2) * d2,
              "face_normals": [side * un + 0.3 * np.cross(un, d2), side * un]}
        p = rng.normal(size=3)
        M1, M2 = rng.normal(size=(3, 2)), rng.normal(size=(3, 2))
        [c] = linearize_contact(cb.EdgeEdge(), ContactGeometry(E1, E2, p), space=space,
                                displacements={"E1": M1, "E2": M2})

        def g(x, p=p, q=q, d1=d1, d2=d2, M1=M1, M2=M2, out=side * un):
            # signed distance of the moved lines along their unit common normal, oriented out
            # of the stationary part (its face normals point along `out`)
            R = _rot(x[3:6])
            a1 = p + x[:3] + R @ (q - p + M1 @ x[6:])
            w = np.cross(R @ d1, d2)
            w = w / np.linalg.norm(w) * np.sign(w @ out)
            return float((a1 - (q + M2 @ x[6:])) @ w)

        # the kernel's row is the gradient scaled by |v1 × v2| > 0 (edge directions are scaled to
        # unit max-norm): check direction, sign and proportionality
        Xs = rng.normal(size=(4, 8))
        fd = np.array([_central(g, X) for X in Xs])
        lin = Xs @ np.array(c.row, dtype=float)
        lam = float(lin @ fd / (fd @ fd))
        assert lam > 0
        assert np.allclose(lin, lam * fd, rtol=1e-5, atol=1e-7)
        done += 1
