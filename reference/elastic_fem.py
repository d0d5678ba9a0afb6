r"""Plane-strain linear elasticity under gravity on scikit-fem: the at-rest stress of a soil body.

Independent of :mod:`sph`. SI units; x horizontal, z upwards from the base (z = 0); tension positive.

Problem: a body between the base z = 0 and a ground surface z = s(x) (a polyline over [0, L]), its own weight
:math:`\rho g` downwards, the base fixed, the sides x = 0 and x = L on rollers (u_x = 0), the ground surface free:

.. math:: \nabla\cdot\boldsymbol\sigma - \rho g\,\mathbf{e}_z = 0, \qquad
   \boldsymbol\sigma = \lambda\,\mathrm{tr}\,\boldsymbol\varepsilon\,\mathbf{I} + 2\mu\boldsymbol\varepsilon,

in the weak form :math:`\int \boldsymbol\sigma(\mathbf u) : \boldsymbol\varepsilon(\mathbf v) = -\int \rho g\, v_z`,
quadratic triangles (``ElementTriP2``). The mesh maps a structured grid onto the body: nx cells across (the
surface's kinks on grid lines), nz cells from the base to s(x) in each column, each quad cut in two triangles.
The stress, piecewise linear and discontinuous, is projected onto discontinuous linear elements and read at
any points (:meth:`ElasticSolution.stress_at`).

Exact for a flat layer (s = H): the stress is linear, sigma_zz = -rho g (H - z), sigma_xx = nu/(1 - nu)
sigma_zz, which quadratic elements reproduce to round-off (tests/test_elastic_fem.py).
"""

from dataclasses import dataclass

import numpy as np
from skfem import Basis, ElementDG, ElementTriP1, ElementTriP2, ElementVector, LinearForm, MeshTri, asm, condense, solve
from skfem.helpers import sym_grad
from skfem.models.elasticity import linear_elasticity, linear_stress


@dataclass(frozen=True)
class SoilBody:
    """A body over [0, length] between z = 0 and the ground surface through ``surface`` (m, (k, 2) points
    (x, z) with x from 0 to ``length`` increasing, z > 0); young_modulus E (Pa), poisson_ratio nu (-),
    unit_weight rho g (N/m^3)."""

    length: float
    surface: tuple
    young_modulus: float
    poisson_ratio: float
    unit_weight: float

    def __post_init__(self):
        points = np.asarray(self.surface, dtype=np.float64)
        if points.ndim != 2 or points.shape[1] != 2 or points.shape[0] < 2:
            raise ValueError(f"surface: give (x, z) points, at least two, got shape {points.shape}")
        if not (np.isclose(points[0, 0], 0.0) and np.isclose(points[-1, 0], self.length)):
            raise ValueError(f"surface: must run from x = 0 to x = length = {self.length!r} m")
        if np.any(np.diff(points[:, 0]) <= 0.0) or np.any(points[:, 1] <= 0.0):
            raise ValueError("surface: x must increase and z stay above the base")
        if not -1.0 < self.poisson_ratio < 0.5:
            raise ValueError(f"poisson_ratio = {self.poisson_ratio!r}: must lie in (-1, 0.5)")

    def height(self, x):
        """The ground surface s(x) (m)."""
        points = np.asarray(self.surface, dtype=np.float64)
        return np.interp(x, points[:, 0], points[:, 1])


@dataclass
class ElasticSolution:
    """The solved body: its mesh, displacement basis and dofs, and the projected stress components."""

    body: SoilBody
    mesh: MeshTri
    basis: Basis
    displacement: np.ndarray
    stress_basis: Basis
    stress_fields: dict

    def stress_at(self, points):
        """sigma_xx, sigma_zz, sigma_xz (Pa, tension positive) at ``points`` (n, 2) inside the body: a dict of
        (n,) arrays."""
        points = np.ascontiguousarray(np.asarray(points, dtype=np.float64).T)
        probes = self.stress_basis.probes(points)
        return {name: probes @ field for name, field in self.stress_fields.items()}


def _mesh(body, columns, layers):
    points = np.asarray(body.surface, dtype=np.float64)
    # the kinks of the surface on grid lines: columns shared out over the surface's segments by their lengths
    widths = np.diff(points[:, 0])
    shares = np.maximum(1, np.round(columns * widths / body.length).astype(int))
    x = np.concatenate([np.linspace(a, b, n + 1)[:-1] for a, b, n in zip(points[:-1, 0], points[1:, 0], shares)]
                       + [[body.length]])
    eta = np.linspace(0.0, 1.0, layers + 1)
    nodes_x = np.repeat(x, layers + 1)
    nodes_z = np.outer(body.height(x), eta).ravel()
    number = np.arange(x.size * (layers + 1)).reshape(x.size, layers + 1)
    a, b = number[:-1, :-1].ravel(), number[1:, :-1].ravel()
    c, d = number[1:, 1:].ravel(), number[:-1, 1:].ravel()
    triangles = np.concatenate([np.stack([a, b, c]), np.stack([a, c, d])], axis=1)
    return MeshTri(np.stack([nodes_x, nodes_z]), triangles)


def solve_at_rest(body, columns=80, layers=40):
    """The at-rest stress of ``body`` (module docstring) on about ``columns`` x ``layers`` quads cut in two."""
    mesh = _mesh(body, columns, layers)
    basis = Basis(mesh, ElementVector(ElementTriP2()), intorder=4)
    nu = body.poisson_ratio
    lame = body.young_modulus * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    shear = body.young_modulus / (2.0 * (1.0 + nu))
    stiffness = asm(linear_elasticity(lame, shear), basis)

    @LinearForm
    def weight(v, w):
        return -body.unit_weight * v[1]

    load = asm(weight, basis)
    base = basis.get_dofs(lambda x: np.isclose(x[1], 0.0)).all()
    sides = basis.get_dofs(lambda x: np.isclose(x[0], 0.0) | np.isclose(x[0], body.length)).all("u^1")
    fixed = np.unique(np.concatenate([base, sides]))
    displacement = solve(*condense(stiffness, load, D=fixed))
    stress_basis = basis.with_element(ElementDG(ElementTriP1()))
    stress = linear_stress(lame, shear)(sym_grad(basis.interpolate(displacement)))
    fields = {"xx": stress_basis.project(stress[0, 0]), "zz": stress_basis.project(stress[1, 1]),
              "xz": stress_basis.project(stress[0, 1])}
    return ElasticSolution(body, mesh, basis, displacement, stress_basis, fields)
