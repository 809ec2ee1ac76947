"""The rigid axial body degree of freedom of the monolithic FSI (matcal.fsi.body), on a free sphere.

Truths: the start of the fall from rest in ideal fluid, a = (rho_s - rho_f) g /
(rho_s + rho_f/2); the terminal velocity where the engine's own steady drag
(steady solver in the sphere's frame, same mesh) equals the net weight, and the
Clift-Grace-Weber standard drag curve; the axial momentum balance of body + fluid
in a closed tank (walls' reactions the only outside force besides the net weight),
integrated in the test from the fields.
"""
import sys
from pathlib import Path

import numpy as np
import pytest

from matcal.errors import InputError
from matcal.fsi.body import AxialBody
from matcal.fsi.cases import sphere as S
from matcal.fsi.coupling import MonolithicFSI
from matcal.fsi.fluid import FluidProperties

sys.path.insert(0, str(Path(__file__).parent))


def test_release_from_rest_has_the_added_mass_acceleration():
    """First step (1e-4 of the viscous time a^2/nu = 12.5) from rest, h = a/20 at the sphere."""
    st = S.SphereSetup(h_sphere=0.025)
    fsi = S.build(st, 1e-4, theta=1.0)
    fsi.step()
    a = -fsi.body_state.U / fsi.dt
    # measured -0.97 % (h = a/10: -1.8 %: the discrete no-slip layer adds mass, first order in h)
    assert a == pytest.approx(S.release_acceleration(st), rel=0.02)
    assert fsi.body_state.Z == pytest.approx(-a * fsi.dt ** 2, rel=1e-9)  # backward Euler: Z = dt U
    assert fsi.jmin > 0.999  # the mesh translates rigidly


def test_terminal_velocity_matches_steady_drag_and_drag_curve():
    """Backward Euler with large steps marches the free fall to its steady state (Re ~ 44):
    there the engine's steady drag at that speed equals the net weight, and the speed is the
    Clift-Grace-Weber terminal velocity (slip wall at 15 a)."""
    st = S.SphereSetup(h_sphere=0.05)
    tm = S.sphere_tank(st)
    fsi = S.build(st, 2.0, theta=1.0, tmesh=tm)
    us = []
    for _ in range(30):
        fsi.step()
        us.append(-fsi.body_state.U)
    U = us[-1]
    assert abs(us[-1] - us[-2]) < 1e-5 * U  # steady (measured 2e-6 per step)
    assert fsi.body_state.Z < -40 * st.radius  # it fell 100 diameters with the tank window
    drag, _ = S.steady_drag(st, U, tmesh=tm)
    W = S.net_weight(st)
    assert drag == pytest.approx(W, rel=0.01)  # measured -3.7e-7
    assert fsi.force("sphere")[1] == pytest.approx(W, rel=0.01)  # the transient's own force, measured -1.2e-7
    assert U == pytest.approx(S.cgw_terminal_velocity(st), rel=0.03)  # measured -0.81 % (U = 0.8834, Re 44)


@pytest.mark.parametrize("theta", [0.5, 1.0])
def test_momentum_of_body_and_fluid_in_a_closed_tank(theta):
    """Heavy sphere falling from rest in a closed tank (fluid held at rest on top and bottom,
    slip side wall): m U + int rho v_z dV changes only by the impulse of the net weight and the
    end walls' reactions."""
    st = S.SphereSetup(h_sphere=0.05, closed=True, side=3.0, below=4.0, above=6.0, h_far=0.5)
    fsi = S.build(st, 0.1, theta=theta)
    m = st.rho_s * st.volume

    def momentum():
        return m * fsi.body_state.U + S.fluid_momentum(fsi)

    P0, impulse, worst, Pmax = momentum(), 0.0, 0.0, 0.0
    for _ in range(8):
        fsi.step()
        impulse += fsi.dt * (fsi.body.force_N + fsi.reaction("bottom")[1] + fsi.reaction("top")[1])
        P = momentum()
        Pmax = max(Pmax, abs(m * fsi.body_state.U))
        worst = max(worst, abs(P - P0 - impulse))
    assert Pmax > 0.2  # the sphere really moves (m U = -0.26 kg m/s after 8 steps)
    assert worst <= 1e-3 * Pmax  # measured 3e-6 (theta = 0.5)
    # closed tank, incompressible: the fluid moves back as much volume as the sphere displaces
    assert S.fluid_momentum(fsi) == pytest.approx(-st.fluid.rho * st.volume * fsi.body_state.U, rel=0.01)


def test_body_refuses_what_it_cannot_do():
    st = S.SphereSetup(h_sphere=0.1, h_far=2.0)
    tm = S.sphere_tank(st)
    still = lambda t, X: (np.zeros_like(X), np.zeros_like(X))  # noqa: E731
    args = (tm, FluidProperties(1.0, 0.02), None, {"sphere": still, "bottom": still})
    kw = dict(dt=0.1, axisymmetric=True, symmetry=("axis",))
    with pytest.raises(InputError, match="not prescribed"):
        MonolithicFSI(*args, body=AxialBody(1.0, 0.0, ("hull",)), **kw)
    with pytest.raises(InputError, match=">= 0 kg"):
        MonolithicFSI(*args, body=AxialBody(-1.0, 0.0, ("sphere",)), **kw)
    with pytest.raises(InputError, match="shape_derivative"):
        MonolithicFSI(*args, body=AxialBody(1.0, 0.0, ("sphere",)), shape_derivative=True, **kw)
    with pytest.raises(InputError, match="slip"):
        S.SphereSetup(wall="rough").check()


def test_free_tank_with_an_oscillating_plate_is_an_isolated_system():
    """The closed tank itself is the free body (walls, floor and lid carried, 0.5 kg of tank mass),
    with an annular plate clamped to its wall released in viscous fluid, no gravity: nothing acts
    from outside, so the axial momentum of tank + plate + fluid stays what it is, and the loss of
    kinetic (tank included) + elastic energy equals the dissipation (midpoint rule)."""
    from test_fsi_axisym import R_IN, R_TANK, _dissipation, _energies, plate_mesh
    from matcal.fsi.coupling import SolidProperties

    still = lambda t, X: (np.zeros_like(X), np.zeros_like(X))  # noqa: E731
    walls = ("wall", "bottom", "top")
    m = 0.5
    fsi = MonolithicFSI(plate_mesh(), FluidProperties(1000.0, 1e-3), SolidProperties(2e5, 0.4, 1000.0),
                        {n: still for n in walls}, dt=0.008, theta=0.5, pin_pressure=True, axisymmetric=True,
                        symmetry=("axis",), rtol=1e-10, body=AxialBody(m, 0.0, walls))
    sd = fsi.solid_dofs
    ax = sd[sd % 2 == 1]
    fsi.v[ax] = 0.05 * ((R_TANK - fsi.bv.doflocs[0, ax]) / (R_TANK - R_IN)) ** 2  # m/s, axial
    fsi.vo[:] = fsi.v
    ez = np.zeros(fsi.nv)
    ez[1::2] = 1.0

    def momentum():  # kg m/s, full circumference
        return m * fsi.body_state.U + S.fluid_momentum(fsi) + 2 * np.pi * float(ez @ (fsi.Ms @ fsi.v))

    def energy():  # J per radian
        return sum(_energies(fsi)) + 0.5 * m * fsi.body_state.U ** 2 / (2 * np.pi)

    P0 = momentum()  # the plate's, before the first step projects the field
    fsi.step()
    e0, P1, dissipated = energy(), momentum(), 0.0
    umax = 0.0
    for _ in range(12):
        v_old = fsi.v.copy()
        fsi.step()
        dissipated += fsi.dt * _dissipation(fsi, v_old, fsi.v)
        umax = max(umax, abs(fsi.body_state.U))
    lost = e0 - energy()
    assert umax > 1e-3 * 0.05  # the tank recoils (measured 0.87 mm/s)
    assert momentum() == pytest.approx(P0, abs=1e-3 * abs(P0))  # measured 3.3e-5 (12 steps after the first)
    assert lost > 0.5 * e0  # measured 84 % dissipated
    assert lost == pytest.approx(dissipated, rel=0.005)  # measured -1.5e-4
