"""Perturbed nominal trajectories (PNT, paper §6): target poses and command velocities.

A PNT is a sequence of contact states C_0 .. C_l with target poses dX_0 .. dX_l (perturbations of
the pose away from the critical point) and command velocities v_i parallel to
``dX_{i+1} − dX_i``; each step establishes one more primitive contact.  Two ways to give it,
one value type (:class:`PNT`):

* :func:`pnt_from_virtual_constraints` — in each contact state the designer pins the pose with
  ``6 − k`` *virtual constraints* (imaginary faces: rows ``n · X = d_i`` over the pose
  variables, e.g. an existing face offset by d_i), k the rank of the state's C-surface normals;
  :func:`target_pose` solves for the pose and reports dependent constraints or a pose outside the
  state's region;
* :func:`pnt_from_rays` — an initial pose dX_0 plus the command velocities: the next target pose
  is the first new primitive contact along the ray ``dX_i + s v_i`` (:func:`ray_shoot` over
  every contact polytope: the least ``s >= 0`` with the point in H_j; exact in exact mode).

Target poses are evaluated on the nominal model (tolerance variables 0).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from .errors import InputError
from .numbers import Mode, fmpq_mat_to_array, to_fmpq_mat
from .polytope import HPolytope
from .space import Space
from .uncertainty import as_vector, dot, pose_indices

__all__ = [
    "PNT",
    "first_contact",
    "pinning_axes",
    "pnt_from_rays",
    "pnt_from_targets",
    "pnt_from_virtual_constraints",
    "ray_shoot",
    "surface_row",
    "target_pose",
]


@dataclass(frozen=True, eq=False)
class PNT:
    """A perturbed nominal trajectory (paper §6).

    Attributes
    ----------
    space : Space
        The generalized space (pose, then tolerance variables).
    mode : Mode
    states : tuple of tuple of str
        Contact labels of C_0 .. C_l (``states[i + 1] = states[i] + (new_contacts[i],)``).
    targets : tuple of ndarray of shape (n_pose,)
        dX_0 .. dX_l.
    velocities : tuple of ndarray of shape (n_pose,)
        v_0 .. v_{l−1}: ``dX_{i+1} = dX_i + steps[i] · v_i``.
    new_contacts : tuple of str
        The primitive contact established by step i.
    steps : tuple of numbers
        Ray parameters s_i (1 when the PNT was given by target poses).
    source : str
        ``"targets"``, ``"virtual constraints"`` or ``"rays"``.
    """

    space: Space
    mode: Mode
    states: tuple[tuple[str, ...], ...]
    targets: tuple[np.ndarray, ...]
    velocities: tuple[np.ndarray, ...]
    new_contacts: tuple[str, ...]
    steps: tuple[Any, ...]
    source: str

    def target_points(self) -> tuple[np.ndarray, ...]:
        """The target poses as generalized points (tolerance variables 0)."""
        return tuple(_full(self.space, t, self.mode) for t in self.targets)


def _full(space: Space, pose: np.ndarray, mode: Mode) -> np.ndarray:
    pidx = pose_indices(space)
    out = as_vector([0] * space.dim, mode)
    out[pidx] = pose
    return out


def _row(space: Space, row: Any, mode: Mode, field: str) -> np.ndarray:
    """A virtual-constraint row over the pose variables: a sequence or a mapping name → coeff."""
    pidx = pose_indices(space)
    if isinstance(row, Mapping):
        out = as_vector([0] * len(pidx), mode)
        for name, c in row.items():
            col = space.index(name)
            if col not in pidx:
                raise InputError(f"virtual constraint uses non-pose variable {name!r}",
                                 field=field, fix="virtual constraints act on the pose only")
            out[pidx.index(col)] = as_vector([c], mode)[0]
        return out
    r = as_vector(row, mode)
    if r.shape != (len(pidx),):
        raise InputError(f"virtual constraint has {r.shape[0]} coefficients", field=field,
                         fix=f"give one per pose variable {[space.names[c] for c in pidx]}")
    return r


def surface_row(H: HPolytope, label: str, mode: Mode) -> tuple[np.ndarray, Any]:
    """The C-surface descriptor (N, D) of a primitive contact polytope (its one equality row)."""
    if H.A_eq.shape[0] != 1:
        raise InputError(f"contact {label} has {H.A_eq.shape[0]} equality rows",
                         field=label, fix="a primitive contact polytope has one C-surface row")
    P = H.to_mode(mode)
    return as_vector(P.A_eq[0], mode), P.b_eq[0]


def _rank(rows: list[np.ndarray], mode: Mode) -> int:
    if not rows:
        return 0
    A = np.array(rows, dtype=object if mode is Mode.EXACT else float)
    if mode is Mode.EXACT:
        return int(to_fmpq_mat(A).rank())
    return int(np.linalg.matrix_rank(A, tol=1e-10 * max(1.0, float(np.max(np.abs(A))))))


def pinning_axes(normals: Sequence[np.ndarray], n_pose: int, mode: Mode) -> list[int]:
    """The pose axes that pin a contact state's free dofs (paper §6, fig. 4b).

    Greedily, in pose-variable order, the axes ``e_j`` independent of the state's C-surface
    normals (pose parts, each shape (n_pose,)) and of the axes chosen before: ``n_pose − k``
    of them (k the rank of the normals), so that the virtual constraints ``X_j = d_j`` on them
    together with the C-surfaces fix one pose.
    """
    rows = [as_vector(list(r), mode) for r in normals]
    rank = _rank(rows, mode)
    out: list[int] = []
    for j in range(n_pose):
        e = as_vector([1 if k == j else 0 for k in range(n_pose)], mode)
        if _rank([*rows, e], mode) > rank:
            rows.append(e)
            rank += 1
            out.append(j)
    return out


def target_pose(space: Space, contacts: Mapping[str, HPolytope], state: Sequence[str],
                virtual: Sequence[tuple[Any, Any]], *, region: HPolytope | None = None,
                mode: Mode = Mode.FLOAT) -> np.ndarray:
    """The target pose dX_i of a contact state pinned by virtual constraints (paper §6, fig. 4b).

    Solves ``N_j^pose · X = D_j`` (the state's C-surfaces at nominal tolerances) together with the
    virtual constraints ``n_i · X = d_i``.

    Parameters
    ----------
    space : Space
    contacts : mapping label → HPolytope
        Primitive contact polytopes H_j (one C-surface equality row each, plus extent rows).
    state : sequence of str
        Labels of the state's contacts.
    virtual : sequence of (row, d)
        ``row`` over the pose variables (sequence or mapping name → coefficient).
    region : HPolytope, optional
        The state's region (e.g. a LEGAL cell); the pose must lie in it and in every H_j of the
        state (tolerance variables 0).

    Returns
    -------
    ndarray of shape (n_pose,)

    Raises
    ------
    InputError
        Wrong number of virtual constraints (must be n_pose − k, k the rank of the normals),
        a dependent virtual constraint (named), inconsistent contacts, or a pose outside the
        state's region (the violated rows named).
    """
    pidx = pose_indices(space)
    n_p = len(pidx)
    rows: list[np.ndarray] = []
    rhs: list[Any] = []
    for lab in state:
        if lab not in contacts:
            raise InputError(f"unknown contact {lab!r}", field="state",
                             fix=f"use one of {sorted(contacts)}")
        N, D = surface_row(contacts[lab], lab, mode)
        rows.append(N[pidx])
        rhs.append(D)
    k = _rank(rows, mode)
    if len(virtual) != n_p - k:
        raise InputError(f"the state {tuple(state)} has rank {k}: {n_p - k} virtual constraints "
                         f"pin the pose, {len(virtual)} were given", field="virtual",
                         fix=f"give exactly {n_p - k} virtual constraints")
    basis = list(rows)
    rank = k
    for i, (row, d) in enumerate(virtual):
        r = _row(space, row, mode, f"virtual[{i}]")
        if _rank([*basis, r], mode) == rank:
            raise InputError(f"virtual constraint {i} is dependent on the contacts and the "
                             "constraints before it", field=f"virtual[{i}]",
                             fix="choose an imaginary face whose normal is independent")
        basis.append(r)
        rank += 1
        rows.append(r)
        rhs.append(as_vector([d], mode)[0])
    A = np.array(rows, dtype=object if mode is Mode.EXACT else float).reshape(len(rows), n_p)
    b = as_vector(rhs, mode)
    if mode is Mode.EXACT:
        keep: list[int] = []
        for i in range(len(rows)):
            if _rank([rows[j] for j in [*keep, i]], mode) == len(keep) + 1:
                keep.append(i)
        X = fmpq_mat_to_array(to_fmpq_mat(A[keep]).solve(to_fmpq_mat(b[keep].reshape(-1, 1))))
        x = np.array(X.reshape(-1), dtype=object)
        bad = [i for i in range(len(rows)) if dot(A[i], x) != b[i]]
    else:
        x, *_ = np.linalg.lstsq(A, b, rcond=None)
        bad = [i for i in range(len(rows)) if abs(float(A[i] @ x - b[i])) > 1e-9]
    if bad:
        raise InputError(f"the state's contacts are inconsistent (rows {bad})", field="state")
    point = _full(space, x, mode)
    checks = [(lab, contacts[lab].to_mode(mode)) for lab in state]
    if region is not None:
        checks.append(("region", region.to_mode(mode)))
    for lab, P in checks:
        Pl = P.lift(space) if P.space != space else P
        if not Pl.contains(list(point)):
            viol = [Pl.labels_ub[r] or f"row {r}" for r in range(Pl.A_ub.shape[0])
                    if _gt(dot(as_vector(Pl.A_ub[r], mode), point), Pl.b_ub[r], mode)]
            raise InputError(f"the target pose {[float(q) for q in x]} lies outside "
                             f"{'the region' if lab == 'region' else 'contact ' + lab} of the "
                             f"state (violated: {viol})", field="virtual",
                             fix="move the imaginary faces (change the offsets d_i)")
    return x


def _gt(a: Any, b: Any, mode: Mode) -> bool:
    return bool(a > b) if mode is Mode.EXACT else float(a) > float(b) + 1e-9


def pnt_from_targets(space: Space, states: Sequence[Sequence[str]],
                     targets: Sequence[Any], *, mode: Mode = Mode.FLOAT,
                     source: str = "targets") -> PNT:
    """A PNT from contact states C_0..C_l and target poses dX_0..dX_l: ``v_i = dX_{i+1} − dX_i``.

    Each state must add exactly one contact to the previous one.
    """
    if len(states) != len(targets) or len(states) < 2:
        raise InputError(f"{len(states)} states for {len(targets)} target poses", field="pnt",
                         fix="give one target pose per contact state, at least two")
    n_p = len(pose_indices(space))
    T = []
    for i, t in enumerate(targets):
        x = as_vector(t, mode)
        if x.shape != (n_p,):
            raise InputError(f"target pose has {x.shape[0]} coordinates",
                             field=f"targets[{i}]", fix=f"give {n_p}")
        T.append(x)
    new = []
    for i in range(len(states) - 1):
        a, b = tuple(states[i]), tuple(states[i + 1])
        added = [c for c in b if c not in a]
        if b[:len(a)] != a or len(added) != 1 or len(b) != len(a) + 1:
            raise InputError(f"state {i + 1} {b} must add exactly one contact to {a}",
                             field=f"states[{i + 1}]",
                             fix="list the states so that each step makes one new contact")
        new.append(added[0])
    vel = tuple(T[i + 1] - T[i] for i in range(len(T) - 1))
    one: Any = 1.0 if mode is Mode.FLOAT else Fraction(1)
    return PNT(space, mode, tuple(tuple(s) for s in states), tuple(T), vel, tuple(new),
               (one,) * len(vel), source)


def pnt_from_virtual_constraints(space: Space, contacts: Mapping[str, HPolytope],
                                 states: Sequence[Sequence[str]],
                                 virtual: Sequence[Sequence[tuple[Any, Any]]], *,
                                 regions: Sequence[HPolytope | None] | None = None,
                                 mode: Mode = Mode.FLOAT) -> PNT:
    """A PNT whose target pose in each state is pinned by virtual constraints (paper §6)."""
    if len(virtual) != len(states):
        raise InputError("give one list of virtual constraints per contact state",
                         field="virtual")
    regs = list(regions) if regions is not None else [None] * len(states)
    targets = []
    for i, (st, vc) in enumerate(zip(states, virtual, strict=True)):
        try:
            targets.append(target_pose(space, contacts, st, vc, region=regs[i], mode=mode))
        except InputError as e:
            raise e.with_context(field_prefix=f"states[{i}]") from None
    return pnt_from_targets(space, states, targets, mode=mode, source="virtual constraints")


def ray_shoot(H: HPolytope, x0: np.ndarray, v: np.ndarray) -> tuple[Any, Any] | None:
    """The interval ``[s_lo, s_hi]`` of ``s >= 0`` with ``x0 + s v ∈ H`` (None if empty).

    Exact in exact mode (rational interval arithmetic; no LP).  ``s_hi`` may be ``None``
    (unbounded).  Space bounds of H count as rows.
    """
    mode = H.mode
    x = as_vector(x0, mode)
    w = as_vector(v, mode)
    lo: Any = 0.0 if mode is Mode.FLOAT else Fraction(0)
    hi: Any = None
    tol = 1e-12

    def zero(q: Any) -> bool:
        return q == 0 if mode is Mode.EXACT else abs(float(q)) <= tol

    rows = [(as_vector(H.A_ub[r], mode), H.b_ub[r]) for r in range(H.A_ub.shape[0])]
    lb, ub = H.space.bounds(mode)
    for j in range(H.space.dim):
        e = as_vector([0] * H.space.dim, mode)
        e[j] = e[j] + 1
        if ub[j] is not None:
            rows.append((e, ub[j]))
        if lb[j] is not None:
            rows.append((-e, -lb[j]))
    for r in range(H.A_eq.shape[0]):
        a, b = as_vector(H.A_eq[r], mode), H.b_eq[r]
        av, ax = dot(a, w), dot(a, x)
        if zero(av):
            if not zero(ax - b):
                return None
            continue
        s = (b - ax) / av
        lo = max(lo, s)
        hi = s if hi is None else min(hi, s)
    for a, b in rows:
        av, ax = dot(a, w), dot(a, x)
        if zero(av):
            if (ax > b) if mode is Mode.EXACT else float(ax) > float(b) + 1e-9:
                return None
            continue
        s = (b - ax) / av
        if av > 0:
            hi = s if hi is None else min(hi, s)
        else:
            lo = max(lo, s)
    if hi is not None and (lo > hi if mode is Mode.EXACT else float(lo) > float(hi) + 1e-12):
        return None
    return lo, hi


def first_contact(contacts: Mapping[str, HPolytope], x0: np.ndarray, v: np.ndarray,
                  exclude: Sequence[str] = ()) -> tuple[Any, tuple[str, ...]]:
    """The first primitive contact along the ray ``x0 + s v``: ``(s, labels)`` (ties listed).

    Raises
    ------
    InputError
        If the ray reaches no contact.
    """
    best: Any = None
    labels: list[str] = []
    for lab, H in contacts.items():
        if lab in exclude:
            continue
        iv = ray_shoot(H, x0, v)
        if iv is None:
            continue
        s = iv[0]
        if best is None or s < best:
            best, labels = s, [lab]
        elif s == best:
            labels.append(lab)
    if best is None:
        raise InputError("the command velocity reaches no new primitive contact",
                         field="velocities", fix="aim the velocity at the next contact")
    return best, tuple(labels)


def pnt_from_rays(space: Space, contacts: Mapping[str, HPolytope], dX0: Any,
                  velocities: Sequence[Any], *, initial_state: Sequence[str] = (),
                  mode: Mode = Mode.FLOAT) -> PNT:
    """A PNT from an initial pose and command velocities (paper §6): ray shooting.

    From dX_i, the next target pose dX_{i+1} is the first point of the ray ``dX_i + s v_i``
    (s >= 0, tolerance variables 0) in a primitive contact polytope not yet in the state.

    Raises
    ------
    InputError
        A velocity leaving an active C-surface (not tangent), a ray that reaches no contact,
        a ray that touches a new contact at s = 0, or a tie (two new contacts at once: the
        paper's procedure adds one contact per step).
    """
    pidx = pose_indices(space)
    Hs = {lab: H.to_mode(mode).lift(space) if H.space != space else H.to_mode(mode)
          for lab, H in contacts.items()}
    x = as_vector(dX0, mode)
    if x.shape != (len(pidx),):
        raise InputError(f"dX_0 has {x.shape[0]} coordinates", field="dX0",
                         fix=f"give {len(pidx)} pose coordinates")
    state = tuple(initial_state)
    states, targets, vels, new, steps = [state], [x], [], [], []
    for i, v in enumerate(velocities):
        vv = as_vector(v, mode)
        if vv.shape != (len(pidx),):
            raise InputError(f"velocity has {vv.shape[0]} coordinates",
                             field=f"velocities[{i}]", fix=f"give {len(pidx)}")
        wf = _full(space, vv, mode)
        for lab in state:
            N, _ = surface_row(Hs[lab], lab, mode)
            nw = dot(N, wf)
            if (nw != 0) if mode is Mode.EXACT else abs(float(nw)) > 1e-12:
                raise InputError(f"velocity {i} leaves the C-surface of active contact {lab}",
                                 field=f"velocities[{i}]",
                                 fix="project it onto the tangent space "
                                     "(fmkernel.uncertainty.tangent_velocity)")
        s, labs = first_contact(Hs, _full(space, x, mode), wf, exclude=state)
        if (s == 0) if mode is Mode.EXACT else float(s) <= 1e-12:
            raise InputError(f"dX_{i} already touches contact(s) {labs} outside the state",
                             field=f"velocities[{i}]", fix="start from a pose clear of them")
        if len(labs) != 1:
            raise InputError(f"velocity {i} makes contacts {labs} at the same time",
                             field=f"velocities[{i}]",
                             fix="perturb the velocity so that one contact is made per step")
        x = x + vv * s
        state = (*state, labs[0])
        states.append(state)
        targets.append(x)
        vels.append(vv)
        new.append(labs[0])
        steps.append(s)
    return PNT(space, mode, tuple(states), tuple(targets), tuple(vels), tuple(new),
               tuple(steps), "rays")
