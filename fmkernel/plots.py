"""Pictures of a pipeline report (issue 7, deliverable 4): ``fmkernel plan PLAN --plot DIR``.

Three kinds of figure, each written atomically (:func:`fmkernel.io.write_atomic`):

* the contact-state **lattice** (paper §5) of each PNT's critical point with the PNT's path
  C_0 → … → C_l highlighted: graphviz DOT always, a PNG through ``dot`` when it is installed,
  else a matplotlib drawing (:func:`lattice_path_dot`, :func:`draw_lattice`);
* the **parts at each critical point** (matplotlib 3-D; planar parts are extruded along y),
  with the moving part's features in contact marked (:func:`draw_parts`);
* for planar plans, the **(dx, dz) slices** of the uncertainty regions R_i and forward
  projections F_i of each PNT (paper §6): the set of (dx, dz) of the region's points with the
  tolerance variables at their nominal value 0, the other pose variables and the lifted
  auxiliary variables free.  Each slice is a convex polygon computed by LP along directions
  (:func:`slice_polygon`): its vertices are LP optima, hence points of the slice, and its edges
  are supported by the LP's values.

matplotlib is imported only when a figure is drawn; without it :func:`write_plots` raises an
:class:`~fmkernel.errors.InputError` (exit 2 on the command line).
"""

from __future__ import annotations

import io
import itertools
import math
import shutil
import subprocess
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import linprog

from .errors import FmkernelError, InputError
from .io import write_atomic
from .lattice import Lattice, lattice_to_dot

__all__ = [
    "RegionSlice",
    "draw_lattice",
    "draw_parts",
    "draw_slices",
    "lattice_path_dot",
    "prepare_plot_dir",
    "region_slices",
    "slice_polygon",
    "write_plots",
]

PATH_COLOR = "#d62728"


@dataclass(frozen=True)
class RegionSlice:
    """The (dx, dz) slice of one region of a PNT.

    Attributes
    ----------
    label : str
        ``R_0``, ``F_0``, ``R_1``, …
    vertices : ndarray, shape (k, 2)
        The slice polygon's vertices (dx, dz), counter-clockwise; k = 1 or 2 for a point or a
        segment; k = 0 when the slice is empty.
    """

    label: str
    vertices: np.ndarray


# ---------------------------------------------------------------------------------------------
# Lattice
# ---------------------------------------------------------------------------------------------
def lattice_path_dot(lattice: Lattice, path: Sequence[Any]) -> str:
    """DOT text of the lattice (:func:`fmkernel.lattice.lattice_to_dot`) with a path drawn red.

    Parameters
    ----------
    lattice : Lattice
    path : sequence of ContactState or None
        The lattice node of each state C_0 … C_l (``PathCheck.nodes``); None entries (a state
        that is not a node) are skipped.
    """
    dot = lattice_to_dot(lattice)
    index = {s.key: k for k, s in enumerate(lattice.states)}
    ks = [index[n.key] for n in path if n is not None and n.key in index]
    extra = [f'  s{k} [color="{PATH_COLOR}", fontcolor="{PATH_COLOR}", penwidth=2.5];'
             for k in ks]
    for a, b in itertools.pairwise(ks):
        lo, hi = (a, b) if (a, b) in set(lattice.edges) else (b, a)
        old = f"  s{lo} -> s{hi} [arrowhead=none];"
        new = f'  s{lo} -> s{hi} [arrowhead=none, color="{PATH_COLOR}", penwidth=2.5];'
        dot = dot.replace(old, new)
    body = dot.rstrip().removesuffix("}")
    return body + "\n".join(extra) + ("\n" if extra else "") + "}\n"


def _layout(lattice: Lattice) -> dict[int, tuple[float, float]]:
    """Node positions: one row per number of contacts, nodes spread evenly in each row."""
    rows: dict[int, list[int]] = {}
    for k, s in enumerate(lattice.states):
        rows.setdefault(len(s.contacts), []).append(k)
    width = max(len(r) for r in rows.values())
    pos = {}
    for level, (_, ks) in enumerate(sorted(rows.items())):
        for j, k in enumerate(ks):
            pos[k] = ((j + 0.5) * width / len(ks), float(level))
    return pos


def draw_lattice(lattice: Lattice, path: Sequence[Any], title: str) -> bytes:
    """A matplotlib PNG of the lattice with the path highlighted (when ``dot`` is missing)."""
    plt = _pyplot()
    pos = _layout(lattice)
    on_path = {n.key for n in path if n is not None}
    keys = [n.key for n in path if n is not None]
    pairs = list(itertools.pairwise(keys))
    steps = set(pairs) | {(b, a) for a, b in pairs}
    width = max(x for x, _ in pos.values()) + 1
    levels = max(y for _, y in pos.values()) + 1
    fig, ax = plt.subplots(figsize=(min(3 + 1.5 * width, 20), 1.5 + 1.2 * levels))
    for i, j in lattice.edges:
        (x0, y0), (x1, y1) = pos[i], pos[j]
        hot = (lattice.states[i].key, lattice.states[j].key) in steps
        ax.plot([x0, x1], [y0, y1], color=PATH_COLOR if hot else "0.6",
                lw=2.5 if hot else 0.8, zorder=1)
    for k, s in enumerate(lattice.states):
        x, y = pos[k]
        label = "{" + ", ".join(s.contacts) + "}" if s.contacts else "∅"
        if not s.valid:
            label += "\n(not valid)"
        hot = s.key in on_path
        ax.text(x, y, label, ha="center", va="center", fontsize=10, zorder=2,
                color=PATH_COLOR if hot else ("black" if s.exact else "0.4"),
                bbox={"boxstyle": "round", "fc": "white",
                      "ec": PATH_COLOR if hot else ("black" if s.exact else "0.6"),
                      "lw": 2 if hot else 0.8, "ls": "-" if s.exact or hot else "--"})
    ax.set_xlim(-0.3, width + 0.3)
    ax.set_ylim(-0.6, levels - 0.4)
    ax.set_axis_off()
    ax.set_title(title + "\n(red: the PNT's path; solid: contact states; dashed: valid sets "
                 "that always come with more contacts)", fontsize=9)
    return _png(fig)


#: Lattices with more states than this are not laid out (graphviz takes minutes on the 26,872
#: valid sets of ``box_peg_blind_hole.toml`` at "bottom"): the PNG lists the PNT's path and
#: the counts, the ``.dot`` file keeps the whole lattice.
MAX_DRAWN_STATES = 400


def _path_only_png(lattice: Lattice, path: Sequence[Any], title: str) -> bytes:
    """A matplotlib PNG of the path C_0 → … → C_l of a lattice too large to draw."""
    plt = _pyplot()
    labels = ["{" + ", ".join(n.contacts) + "}" if n.contacts else "∅"
              for n in path if n is not None]
    valid = sum(1 for s in lattice.states if s.valid)
    fig, ax = plt.subplots(figsize=(7, 1.8 + 0.8 * len(labels)))
    for k, label in enumerate(labels):
        ax.text(0.5, len(labels) - 1 - k, label, ha="center", va="center", fontsize=10,
                color=PATH_COLOR, bbox={"boxstyle": "round", "fc": "white", "ec": PATH_COLOR,
                                        "lw": 2})
    ax.set_xlim(0, 1)
    ax.set_ylim(-0.8, max(len(labels), 1) - 0.2)
    ax.set_axis_off()
    ax.set_title(f"{title}\n{valid} valid sets, {len(lattice.contact_states)} contact states: "
                 "too many to draw\n(the .dot file has them all); red: the PNT's path",
                 fontsize=9)
    return _png(fig)


def _lattice_png(dot: str, lattice: Lattice, path: Sequence[Any], title: str) -> bytes:
    if len(lattice.states) > MAX_DRAWN_STATES:
        return _path_only_png(lattice, path, title)
    exe = shutil.which("dot")
    if exe is None:
        return draw_lattice(lattice, path, title)
    proc = subprocess.run([exe, "-Tpng", "-Gdpi=110"], input=dot.encode(),
                          capture_output=True, check=False)
    if proc.returncode != 0:
        raise FmkernelError(f"graphviz dot failed: {proc.stderr.decode(errors='replace')}")
    return proc.stdout


# ---------------------------------------------------------------------------------------------
# Parts at a critical point
# ---------------------------------------------------------------------------------------------
def draw_parts(stationary: Any, moving: Any, contact_points: np.ndarray, title: str) -> bytes:
    """A matplotlib 3-D PNG of the two parts (world frame) at a critical pose.

    Parameters
    ----------
    stationary, moving : Part
        The stationary part and the moving part placed at the critical pose.
    contact_points : ndarray, shape (k, 3)
        World points to mark (the moving features in contact).
    """
    plt = _pyplot()
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # type: ignore[import-untyped]

    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    pts = []
    for part, color, alpha in ((stationary, "#8c9db5", 0.35), (moving, "#f0a35e", 0.7)):
        m = part.mesh
        tris = np.asarray(m.vertices)[np.asarray(m.faces)]
        ax.add_collection3d(Poly3DCollection(tris, facecolor=color, edgecolor="none",
                                             alpha=alpha))
        V = np.asarray(m.vertices)
        pts.append(V)
        ys = (V[:, 1].min(), V[:, 1].max()) if part.planar else (None,)
        for e in part.edges:
            seg = np.array([e.p0, e.p1], dtype=float)
            for y in ys:
                if y is not None:
                    seg[:, 1] = y
                ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color="0.2", lw=0.8)
    if len(contact_points):
        c = np.asarray(contact_points, dtype=float)
        ax.scatter(c[:, 0], c[:, 1], c[:, 2], color=PATH_COLOR, s=30, depthshade=False,
                   label="features in contact", zorder=5)
        ax.legend(loc="upper left", fontsize=8)
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    mid, half = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 1e-9)
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    ax.view_init(elev=25, azim=-60)
    ax.set_title(title, fontsize=10)
    return _png(fig)


# ---------------------------------------------------------------------------------------------
# Region slices (planar plans)
# ---------------------------------------------------------------------------------------------
def _float_rows(P: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    n = P.space.dim
    A_eq = np.asarray(P.A_eq, dtype=float).reshape(-1, n)
    A_ub = np.asarray(P.A_ub, dtype=float).reshape(-1, n)
    return (A_eq, np.asarray(P.b_eq, dtype=float).reshape(-1), A_ub,
            np.asarray(P.b_ub, dtype=float).reshape(-1))


def _sliced(region: Any, axes: tuple[str, str], fixed: dict[str, float]
            ) -> tuple[Any, ...]:
    """Float rows of ``region`` (HPolytope or LiftedRegion) with ``fixed`` variables as
    equalities, the variables' bounds (e.g. the cone multipliers λ >= 0) and the indices of
    the two slice axes."""
    P = getattr(region, "lifted", region)
    names = list(P.space.names)
    A_eq, b_eq, A_ub, b_ub = _float_rows(P)
    extra = []
    for name, val in fixed.items():
        row = np.zeros(len(names))
        row[names.index(name)] = 1.0
        extra.append((row, val))
    if extra:
        A_eq = np.vstack([A_eq] + [r[None, :] for r, _ in extra])
        b_eq = np.concatenate([b_eq, [v for _, v in extra]])
    bounds = [(None if v.lower is None else float(v.lower),
               None if v.upper is None else float(v.upper)) for v in P.space.variables]
    return A_eq, b_eq, A_ub, b_ub, bounds, names.index(axes[0]), names.index(axes[1])


def slice_polygon(region: Any, axes: tuple[str, str], fixed: dict[str, float], *,
                  directions: int = 64) -> np.ndarray:
    """The convex polygon {(a, b)} of the points of ``region`` with ``fixed`` variables fixed.

    Maximizes u·(a, b) over the region (every other variable free) for ``directions`` unit
    vectors u; the optima are points of the slice, and their convex hull is returned (inner
    approximation, exact for a polygon with at most ``directions`` edges whose normals are
    among the u).

    Parameters
    ----------
    region : HPolytope or LiftedRegion
    axes : (str, str)
        The two slice variables, e.g. ``("dx", "dz")``.
    fixed : dict of str to float
        Variables held fixed (e.g. the tolerance variables at 0).

    Returns
    -------
    ndarray, shape (k, 2)
        Counter-clockwise hull vertices; empty (0, 2) when the slice is empty.
    """
    A_eq, b_eq, A_ub, b_ub, bounds, i, j = _sliced(region, axes, fixed)
    n = A_eq.shape[1]
    pts = []
    for t in np.linspace(0.0, 2 * math.pi, directions, endpoint=False):
        c = np.zeros(n)
        c[i], c[j] = -math.cos(t), -math.sin(t)
        res = linprog(c, A_ub=A_ub if len(A_ub) else None, b_ub=b_ub if len(b_ub) else None,
                      A_eq=A_eq if len(A_eq) else None, b_eq=b_eq if len(b_eq) else None,
                      bounds=bounds, method="highs")
        if res.status == 2:
            return np.zeros((0, 2))
        if res.status != 0:
            raise FmkernelError(f"slice LP failed: {res.message}")
        pts.append((res.x[i], res.x[j]))
    return _hull(np.array(pts))


def _hull(P: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (monotone chain); collinear points dropped."""
    scale = max(float(np.abs(P).max()), 1.0)
    key = np.round(P / (scale * 1e-9))
    _, first = np.unique(key, axis=0, return_index=True)
    pts = sorted(map(tuple, P[np.sort(first)]))
    if len(pts) <= 2:
        return np.array(pts, dtype=float).reshape(-1, 2)

    def cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    eps = 1e-12 * scale * scale
    lower: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= eps:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, float]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= eps:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1], dtype=float)


def region_slices(cp: Any, axes: tuple[str, str] = ("dx", "dz")) -> tuple[RegionSlice, ...]:
    """The slices of R_0, F_0, R_1, … of one PNT (a ``CriticalPointReport`` with ``sound``
    steps), tolerance variables at 0."""
    space = cp.R0.space
    fixed = {v.name: 0.0 for v in space.variables if v.kind != "pose"}
    out = [RegionSlice("R_0", slice_polygon(cp.R0, axes, fixed))]
    for s in cp.sound or ():
        k = s.step.index
        out.append(RegionSlice(f"F_{k}", slice_polygon(s.step.F, axes, fixed)))
        out.append(RegionSlice(f"R_{k + 1}", slice_polygon(s.step.R_next, axes, fixed)))
    return tuple(out)


def draw_slices(slices: Sequence[RegionSlice], axes: tuple[str, str], title: str) -> bytes:
    """A PNG of the slice polygons (F_i filled light, R_i outlined)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 6))
    cmap = plt.get_cmap("tab10")
    for k, s in enumerate(slices):
        V = s.vertices
        if len(V) == 0:
            continue
        color = cmap(k % 10)
        is_f = s.label.startswith("F")
        if len(V) >= 3:
            closed = np.vstack([V, V[:1]])
            if is_f:
                ax.fill(V[:, 0], V[:, 1], color=color, alpha=0.18, label=s.label)
                ax.plot(closed[:, 0], closed[:, 1], color=color, lw=1, ls="--")
            else:
                ax.fill(V[:, 0], V[:, 1], color=color, alpha=0.45, label=s.label)
                ax.plot(closed[:, 0], closed[:, 1], color=color, lw=1.8)
        else:
            ax.plot(V[:, 0], V[:, 1], color=color, lw=2.5, marker="o", label=s.label)
    ax.set_xlabel(axes[0])
    ax.set_ylabel(axes[1])
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(fontsize=9)
    ax.set_title(title, fontsize=10)
    return _png(fig)


# ---------------------------------------------------------------------------------------------
# Driver
# ---------------------------------------------------------------------------------------------
def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError:
        raise InputError("--plot needs matplotlib, which is not installed", field="--plot",
                         fix="pip install matplotlib") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _png(fig: Any) -> bytes:
    plt = _pyplot()
    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()


def _feature_point(f: Any) -> np.ndarray:
    """A point (3,) marking a feature: a vertex's position, an edge's midpoint, a face's
    reference point."""
    if hasattr(f, "position"):
        return np.array(f.position, dtype=float)
    if hasattr(f, "p0"):
        return (np.array(f.p0, dtype=float) + np.array(f.p1, dtype=float)) / 2
    return np.array(f.point, dtype=float)


def _safe(s: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in s)


def prepare_plot_dir(directory: str | Path) -> Path:
    """Check that matplotlib imports and create ``directory`` (before any work is done).

    Raises
    ------
    InputError
        matplotlib is missing, ``directory`` is a file or cannot be created.
    """
    _pyplot()
    d = Path(directory)
    if d.exists() and not d.is_dir():
        raise InputError(f"{d} is not a directory", field="--plot",
                         fix="give a directory name (it is created if needed)")
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create {d}: {exc.strerror}", field="--plot",
                         fix="choose a writable directory") from None
    return d


def write_plots(rep: Any, directory: str | Path) -> list[Path]:
    """Write every figure of a :class:`~fmkernel.pipeline.PipelineReport` into ``directory``.

    Files: ``lattice-pnt{k}-{cp}.dot`` and ``.png``, ``parts-{cp}.png`` (one per critical
    point), and for planar plans ``regions-pnt{k}-{cp}.png``.  The directory is created if
    needed.  Returns the paths written, in order.

    Raises
    ------
    InputError
        ``directory`` is a file or cannot be created, or matplotlib is missing.
    """
    from .plan import load_assembly

    d = prepare_plot_dir(directory)
    written: list[Path] = []

    def put(name: str, data: str | bytes) -> None:
        p = d / name
        write_atomic(p, data)
        written.append(p)

    asm = load_assembly(rep.plan, check_poses=False)
    drawn: set[str] = set()
    for c in rep.critical_points:
        stem = f"pnt{c.pnt_index}-{_safe(c.critical_point)}"
        dot = lattice_path_dot(c.lattice, c.path.nodes)
        put(f"lattice-{stem}.dot", dot)
        title = f"contact-state lattice at {c.critical_point}, pnt[{c.pnt_index}]"
        put(f"lattice-{stem}.png", _lattice_png(dot, c.lattice, c.path.nodes, title))
        if c.critical_point not in drawn:
            drawn.add(c.critical_point)
            pose = asm.critical_point(c.critical_point).pose
            moving = asm.moving_at(pose)
            marks = [_feature_point(moving.feature(pc.moving))
                     for pc in c.verify.contacts.values()]
            put(f"parts-{_safe(c.critical_point)}.png",
                draw_parts(asm.stationary, moving, np.array(marks).reshape(-1, 3),
                           f"{rep.plan.title or rep.plan.source}\n"
                           f"parts at critical point {c.critical_point}"))
        if rep.plan.planar and c.verify.sound is not None:
            axes = ("dx", "dz")
            put(f"regions-{stem}.png",
                draw_slices(region_slices(c.verify, axes), axes,
                            f"(dx, dz) slices of R_i and F_i, pnt[{c.pnt_index}] at "
                            f"{c.critical_point} (tolerances 0, dtheta free)"))
    return written
