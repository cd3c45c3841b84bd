"""A third-party contact type: a moving vertex inside a stationary cylindrical hole.

This is the worked example of ``docs/contacts.md`` ("writing a contact-type plugin").  A plugin
gives a gap function in sympy and an extent rule; the kernel linearizes both.

Stationary feature (a dictionary, since the part model has no cylinders): ``{"name", "kind":
"cylinder", "center" (3,) a point of the axis, "axis" (3,) unit, "radius", "length"}``; the
hole occupies ``0 <= (x − center)·axis <= length``.  Its model error is the wall's offset ``w``
along the solid's outward normal (which points towards the axis): the radius becomes ``ρ − w``.

Register it like any plugin, with an entry point::

    [project.entry-points.fmkernel]
    vertex_cylinder = "vertex_cylinder"

or by hand: ``fmkernel.registry.reset_registry(plugins=[vertex_cylinder])``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import sympy as sp

from fmkernel.contacts import Bound, ContactGeometry, GapSymbols, Piece, SymbolicFunction, Term
from fmkernel.hookspecs import hookimpl

__all__ = ["VERTEX_CYLINDER_GAP", "VertexCylinder", "fmkernel_register_contact_types"]


def _radial(s: GapSymbols) -> Any:
    d = s.move(s.params["r"] + s.errors["dr"]) - s.params["c"]
    a = s.params["a"]
    return d - a * d.dot(a)


def _gap(s: GapSymbols) -> Any:
    # positive while the vertex is inside the hole, clear of the wall
    radial = _radial(s)
    return s.params["rho"] - s.errors["w"] - sp.sqrt(radial.dot(radial))


def _axial(s: GapSymbols) -> Any:
    d = s.move(s.params["r"] + s.errors["dr"]) - s.params["c"]
    return s.params["k"] * d.dot(s.params["a"]) + s.params["b"]


_PARAMS = (("r", 3), ("c", 3), ("a", 3))
VERTEX_CYLINDER_GAP = SymbolicFunction("vertex_cylinder", False, (*_PARAMS, ("rho", 1)),
                                       (("dr", 3), ("w", 1)), _gap)
AXIAL = SymbolicFunction("vertex_cylinder_axial", False, (*_PARAMS, ("k", 1), ("b", 1)),
                         (("dr", 3),), _axial)


class VertexCylinder:
    """Moving vertex against the wall of a stationary cylindrical hole."""

    name = "vertex_cylinder"
    planar = False
    gap = VERTEX_CYLINDER_GAP

    def _common(self, geom: ContactGeometry) -> dict[str, Any]:
        p = np.asarray(geom.reference_point, dtype=float)
        V, C = geom.moving, geom.stationary
        return {"r": np.asarray(V["position"], float) - p,
                "c": np.asarray(C["center"], float) - p, "a": np.asarray(C["axis"], float)}

    def gap_term(self, geom: ContactGeometry) -> Term:
        V, C = geom.moving, geom.stationary
        return Term(f"{V['name']} against {C['name']}", self.gap,
                    {**self._common(geom), "rho": float(C["radius"])},
                    {"dr": Bound(V["name"]), "w": Bound(C["name"])})

    def extent(self, geom: ContactGeometry) -> list[Piece]:
        V, C = geom.moving, geom.stationary
        base = self._common(geom)
        err = {"dr": Bound(V["name"])}
        return [Piece("", (
            Term(f"{V['name']} above the bottom of {C['name']}", AXIAL,
                 {**base, "k": 1.0, "b": 0.0}, err),
            Term(f"{V['name']} below the top of {C['name']}", AXIAL,
                 {**base, "k": -1.0, "b": float(C["length"])}, err),
        ))]


@hookimpl
def fmkernel_register_contact_types(register: Callable[[Any], None]) -> None:
    register(VertexCylinder())
