"""A rigid sphere free to move along the axis of a tank: the check case of the body coupling.

The sphere (radius ``a``, density ``rho_s``) is a hole in the axisymmetric
fluid mesh (x = r, y = z); its surface is carried by the free frame of
:mod:`matcal.fsi.body` (velocity U e_z, no rotation, no meshed solid), whose
mass is the sphere's ``rho_s V`` and whose external force is the net weight
``-(rho_s - rho_f) V g`` (the fluid pressure is the dynamic one, so the
buoyancy is added to the body). The whole mesh translates with the sphere:
the tank window follows it, the fluid is held at rest (lab frame) on the
bottom (``"closed"`` tank: also on the top; else the top is traction-free)
and the side wall is a slip wall (v_r = 0) or no-slip (v = 0).

Truths the tests check this case against:

* release from rest: a = (rho_s - rho_f) g / (rho_s + rho_f / 2) (added mass
  of a sphere in unbounded ideal fluid; the first instants are inviscid);
* terminal velocity: the velocity at which the engine's own steady drag
  (:func:`steady_drag`, :func:`matcal.fsi.steady.solve_steady` in the
  sphere's frame, the same mesh and boundaries) equals the net weight, and
  the Clift-Grace-Weber drag curve (:func:`cgw_terminal_velocity`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...errors import InputError
from ..body import AxialBody
from ..coupling import MonolithicFSI
from ..fluid import FluidProperties

__all__ = ["SphereSetup", "sphere_tank", "build", "net_weight", "steady_drag", "cgw_drag_coefficient",
           "cgw_terminal_velocity", "release_acceleration", "fluid_momentum"]


@dataclass(frozen=True)
class SphereSetup:
    """The falling-sphere experiment (SI units; the defaults are dimensionless-like, D = 1).

    Attributes
    ----------
    radius : float, m
    rho_s : float, kg/m^3
    fluid : FluidProperties
    gravity : float, m/s^2 (towards -z)
    side : float, m            tank radius
    below, above : float, m    tank extent under / over the sphere centre
    h_sphere, h_far : float, m element sizes at the sphere and far away
    wall : {"slip", "no-slip"} side wall
    closed : bool              fluid held at rest on the top as well (else traction-free)
    """

    radius: float = 0.5
    rho_s: float = 2.0
    fluid: FluidProperties = field(default_factory=lambda: FluidProperties(rho=1.0, nu=0.02))
    gravity: float = 1.0
    side: float = 7.5
    below: float = 5.0
    above: float = 15.0
    h_sphere: float = 0.05
    h_far: float = 1.5
    wall: str = "slip"
    closed: bool = False

    def check(self) -> None:
        if self.wall not in ("slip", "no-slip"):
            raise InputError(f"sphere tank wall must be 'slip' or 'no-slip', got {self.wall!r}")
        for k in ("radius", "rho_s", "side", "below", "above", "h_sphere", "h_far"):
            if not getattr(self, k) > 0:
                raise InputError(f"sphere setup: {k} must be > 0, got {getattr(self, k)}")
        a = self.radius
        if not (self.side > a and self.below > a and self.above > a):
            raise InputError("sphere setup: the tank must be larger than the sphere")

    @property
    def volume(self) -> float:
        """Sphere volume, m^3."""
        return 4.0 / 3.0 * np.pi * self.radius ** 3


def sphere_tank(setup: SphereSetup):
    """Meridian half-plane of the tank around the sphere at the origin.

    Returns
    -------
    TaggedMesh with boundaries ``axis``, ``sphere``, ``side``, ``bottom``, ``top``.
    """
    from ..meshing import _Gmsh, _curves_where, _extract, _size_field

    s = setup
    s.check()
    a = s.radius
    with _Gmsh() as gmsh:
        occ = gmsh.model.occ
        rect = occ.addRectangle(0.0, -s.below, 0.0, s.side, s.below + s.above)
        (surf,), _ = occ.cut([(2, rect)], [(2, occ.addDisk(0.0, 0.0, 0.0, a, a))])
        occ.synchronize()
        sphere = _curves_where(gmsh, lambda x, y: np.hypot(x, y) < 1.01 * a and x > 1e-9)
        _size_field(gmsh, sphere, s.h_sphere, s.h_far, 0.2 * a, 10 * a,
                    box=(0, 2 * a, -1.5 * a, 6 * a, 4 * s.h_sphere))
        return _extract(gmsh, {"fluid": [surf[1]]}, {
            "axis": _curves_where(gmsh, lambda x, y: x < 1e-9), "sphere": sphere,
            "side": _curves_where(gmsh, lambda x, y: x > s.side - 1e-9),
            "bottom": _curves_where(gmsh, lambda x, y: y < -s.below + 1e-9),
            "top": _curves_where(gmsh, lambda x, y: y > s.above - 1e-9)}, {})


def _still(t, X):
    return np.zeros_like(X), np.zeros_like(X)


def net_weight(setup: SphereSetup) -> float:
    """(rho_s - rho_f) V g, N (the magnitude; it points to -z for a heavy sphere)."""
    return (setup.rho_s - setup.fluid.rho) * setup.volume * setup.gravity


def build(setup: SphereSetup, dt: float, theta: float = 1.0, tmesh=None, **kw) -> MonolithicFSI:
    """The free sphere at rest in the tank (``kw`` go to :class:`MonolithicFSI`)."""
    tm = sphere_tank(setup) if tmesh is None else tmesh
    motion = {"sphere": _still, "bottom": _still}
    symmetry = ("axis",)
    if setup.closed:
        motion["top"] = _still
    if setup.wall == "slip":
        symmetry = ("axis", "side")
    else:
        motion["side"] = _still
    body = AxialBody(mass_kg=setup.rho_s * setup.volume, force_N=-net_weight(setup), carried=("sphere",))
    return MonolithicFSI(tm, setup.fluid, None, motion, dt=dt, theta=theta, axisymmetric=True,
                         symmetry=symmetry, body=body, pin_pressure=setup.closed, **kw)


def release_acceleration(setup: SphereSetup) -> float:
    """(rho_s - rho_f) g / (rho_s + rho_f/2), m/s^2 (magnitude): start of the fall in ideal fluid."""
    rf = setup.fluid.rho
    return (setup.rho_s - rf) * setup.gravity / (setup.rho_s + 0.5 * rf)


def steady_drag(setup: SphereSetup, speed: float, tmesh=None, initial=None):
    """The engine's steady drag (N) on the sphere falling at ``speed`` (m/s), in its frame.

    Same tank and boundaries as :func:`build`: the fluid enters at ``speed``
    through the bottom (and the top when closed, and the side wall when
    no-slip), slip side wall otherwise, traction-free top otherwise.

    Returns
    -------
    drag : float, N (the force of the fluid on the sphere towards +z)
    result : SteadyResult
    """
    from ..steady import body_force, solve_steady

    tm = sphere_tank(setup) if tmesh is None else tmesh

    def stream(x, y):
        return np.array([0 * x, speed + 0 * x])

    def zero(x, y):
        return np.zeros((2, len(x)))

    dirichlet = {"sphere": zero, "bottom": stream}
    symmetry = ("axis", "side") if setup.wall == "slip" else ("axis",)
    if setup.closed:
        dirichlet["top"] = stream
    if setup.wall != "slip":
        dirichlet["side"] = stream
    res = solve_steady(tm.mesh, setup.fluid, dirichlet, axisymmetric=True, symmetry=symmetry,
                       pin_pressure=setup.closed, initial=initial)
    return float(body_force(res, setup.fluid, "sphere")[1]), res


def cgw_drag_coefficient(re):
    """Clift, Grace & Weber (1978) standard drag curve, 20 <= Re <= 260: 24/Re (1 + 0.1935 Re^0.6305)."""
    re = np.asarray(re, float)
    return 24.0 / re * (1.0 + 0.1935 * re ** 0.6305)


def cgw_terminal_velocity(setup: SphereSetup) -> float:
    """Speed (m/s) at which the Clift-Grace-Weber drag equals the net weight (unbounded fluid)."""
    from scipy.optimize import brentq

    d, rf, nu = 2 * setup.radius, setup.fluid.rho, setup.fluid.nu
    W = net_weight(setup)

    def excess(U):
        return cgw_drag_coefficient(U * d / nu) * 0.5 * rf * U * U * np.pi * setup.radius ** 2 - W

    lo, hi = 20 * nu / d, 260 * nu / d
    if excess(lo) > 0 or excess(hi) < 0:
        raise InputError("sphere setup: the terminal Reynolds number is outside 20-260 (the drag curve's range)")
    return float(brentq(excess, lo, hi, xtol=1e-14, rtol=1e-12))


def fluid_momentum(fsi) -> float:
    """Axial momentum of the fluid, 2 pi int rho v_z r dr dz over the current mesh, kg m/s."""
    from skfem import Functional

    @Functional
    def mom(w):
        F = np.eye(2)[:, :, None, None] + w["um"].grad
        J = F[0, 0] * F[1, 1] - F[0, 1] * F[1, 0]
        return w["vel"][1] * J * (w.x[0] + w["um"][0])

    b = fsi.bvf
    return 2 * np.pi * fsi.fluid.rho * float(mom.assemble(b, vel=b.interpolate(fsi.v), um=b.interpolate(fsi.u)))
