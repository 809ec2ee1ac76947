"""Speed, memory and accuracy figures of matcal.solid (prints; no asserts).

Run:  python benchmarks/solid.py            (static section + verification figures)
      python benchmarks/solid.py --quick    (static section only)

Static: the Mold Star 30 sag strip (105 x 38 x 2.1 mm, clamp 16.7 mm, E = 1 MPa,
nu = 0.49, rho = 1120, plane strain, neo-Hookean, mixed u-p). The mesh is the
coarsest element size whose tip is within 0.1 % of a fine reference mesh.
The floor is scipy's solve_bvp on the inextensible heavy-elastica ODE of the
same strip (what a beam model costs).
"""
from __future__ import annotations

import sys
import time
import tracemalloc

import numpy as np
from scipy.integrate import solve_bvp

from matcal.solid import StripModel, solve_static
from matcal.specimen import Specimen

MOLDSTAR = {
    "name": "moldstar30-sag",
    "material": {"name": "Mold Star 30", "density_kg_m3": 1120.0, "poisson": 0.49},
    "geometry": {"length_mm": 105.0, "width_mm": 38.0, "thickness_mm": 2.1, "clamp_mm": 16.7},
    "setup": {"test": "sag", "grid_pitch_mm": 1.0, "clamp_side": "left"},
}
E_THESIS = 1.0e6


def best_of(fn, n=5):
    """Smallest wall time of n calls, s, and the last result."""
    best, out = np.inf, None
    for _ in range(n):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def peak_memory_mb(fn):
    """Peak Python heap allocation during fn(), MB (tracemalloc)."""
    tracemalloc.start()
    fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 2 ** 20


def elastica_floor(kappa):
    """Heavy-elastica ODE (inextensible), tol 1e-8: the cost floor of a sag model."""
    s = np.linspace(0.0, 1.0, 101)
    y = np.vstack([np.zeros_like(s), np.zeros_like(s), s, np.zeros_like(s)])
    for k in np.linspace(kappa / 4, kappa, 4):
        sol = solve_bvp(lambda s, y: np.vstack([y[1], -k * (1 - s) * np.cos(y[0]),
                                                np.cos(y[0]), -np.sin(y[0])]),
                        lambda a, b: np.array([a[0], b[1], a[2], a[3]]), s, y, tol=1e-8,
                        max_nodes=100000)
        y = sol.sol(s)
    return y[2:, -1]


def static_section():
    spec = Specimen.from_dict(MOLDSTAR)
    L = spec.geometry.free_length_mm
    ref_model = StripModel.from_specimen(spec, element_size_mm=0.525, ny=4)
    ref = solve_static(ref_model, E_THESIS).tip_mm
    print("== static: Mold Star 30 sag, E = 1 MPa, plane strain, neo-Hookean mixed ==")
    print(f"reference mesh (0.525 mm, ny=4, {ref_model.n_dofs} dofs): tip = "
          f"({ref[0]:.3f}, {ref[1]:.3f}) mm")
    chosen = None
    for size in (16.8, 8.4, 4.2, 2.1, 1.05):
        m = StripModel.from_specimen(spec, element_size_mm=size)
        tip = solve_static(m, E_THESIS).tip_mm
        err = np.linalg.norm(tip - ref) / L
        print(f"  element {size:5.2f} mm, ny=2: {m.n_dofs:5d} dofs, tip error {100 * err:.4f} % of L")
        if chosen is None and err <= 1e-3:
            chosen = size
    model_build, model = best_of(lambda: StripModel.from_specimen(spec, element_size_mm=chosen), 3)
    t_cold, st = best_of(lambda: solve_static(model, E_THESIS))
    t_warm, st2 = best_of(lambda: solve_static(model, 1.02e6, warm=st))
    mem = peak_memory_mb(lambda: solve_static(StripModel.from_specimen(
        spec, element_size_mm=chosen), E_THESIS))
    kappa = spec.heavy_elastica_number(E_THESIS)
    t_ode, _ = best_of(lambda: elastica_floor(kappa))
    print(f"mesh for 0.1 %: element {chosen} mm -> {model.n_dofs} dofs "
          f"({model.n_u} u + {model.n_p} p)")
    print(f"model build        {1e3 * model_build:8.1f} ms")
    print(f"static solve cold  {1e3 * t_cold:8.1f} ms  ({st.n_newton} Newton its, "
          f"{st.n_steps} load step(s))   target <= 1000 ms")
    print(f"static solve warm  {1e3 * t_warm:8.1f} ms  ({st2.n_newton} Newton its, E +2 %)")
    print(f"peak memory (model build + cold solve, tracemalloc) {mem:.1f} MB")
    print(f"heavy-elastica ODE floor (kappa = {kappa:.2f}) {1e3 * t_ode:8.1f} ms;  "
          f"ratio cold/floor = {t_cold / t_ode:.1f}, warm/floor = {t_warm / t_ode:.1f}")
    print(f"thesis check: tip = ({st.tip_mm[0]:.2f}, {st.tip_mm[1]:.2f}) mm, "
          f"dtip/dE = ({st.dtip_dE[0] * 1e6:.2f}, {st.dtip_dE[1] * 1e6:.2f}) mm/MPa")
    return spec


# == modal: (dynamics section — modal_analysis timing goes here) ==
# == transient: (dynamics section — 1 s of decay transient goes here) ==


def verification_section(spec):
    print("== verification figures (the tests assert tolerances; these are the values) ==")
    rho, g = 1000.0, 9.81
    for plane, nu in (("strain", 0.3), ("strain", 0.49), ("stress", 0.49)):
        L, h = 0.1, 0.001
        fac = 1 / (1 - nu ** 2) if plane == "strain" else 1.0
        E = rho * g * h * L ** 3 / 1e-3 * 12 / (h ** 3 * fac)
        st = solve_static(StripModel.from_dimensions(L, h, nu=nu, density_kg_m3=rho, plane=plane), E)
        w_eb = rho * g * h * L ** 4 / (8 * E * fac * h ** 3 / 12)
        print(f"  small load, plane {plane}, nu={nu}: tip / Euler-Bernoulli - 1 = "
              f"{100 * (-st.tip_mm[1] * 1e-3 / w_eb - 1):+.3f} %")
    for kappa in (5.0, 20.0, 40.0):
        L, h, nu = 0.1, 0.002, 0.3
        E = rho * g * h * L ** 3 / kappa * 12 * (1 - nu ** 2) / h ** 3
        st = solve_static(StripModel.from_dimensions(L, h, nu=nu, density_kg_m3=rho), E)
        err = st.tip_mm * 1e-3 / L - elastica_floor(kappa)
        print(f"  heavy elastica kappa={kappa:4.0f}: tip error (x, y) = ({100 * err[0]:+.3f}, "
              f"{100 * err[1]:+.3f}) % of L")
    r, mu, nu = 0.05, 0.5e6, 0.4
    for nx, ny in ((35, 2), (70, 4)):
        m = StripModel.from_dimensions(0.35, 0.02, nu=nu, density_kg_m3=1000.0, material="svk",
                                       nx=nx, ny=ny,
                                       clamp_edge=lambda Y: np.sqrt(r ** 2 - Y ** 2) - r)
        u = solve_static(m, 2 * mu * (1 + nu), gravity=2.0).tip_mm * 1e-3 - [0.35, 0.0]
        print(f"  Turek-Hron CSM1 {nx}x{ny}: ux = {u[0] * 1e3:.4f} mm ({100 * (u[0] / -7.187e-3 - 1):+.2f} %),"
              f" uy = {u[1] * 1e3:.3f} mm ({100 * (u[1] / -66.10e-3 - 1):+.2f} %)")
    m = StripModel.from_dimensions(0.35, 0.02, nu=nu, density_kg_m3=1000.0, material="svk",
                                   nx=140, ny=4)
    u = solve_static(m, 2 * mu * (1 + nu), gravity=2.0).tip_mm * 1e-3 - [0.35, 0.0]
    print(f"  Turek-Hron CSM1 140x4, straight clamp face: ux {100 * (u[0] / -7.187e-3 - 1):+.2f} %,"
          f" uy {100 * (u[1] / -66.10e-3 - 1):+.2f} %")
    L, h = 0.1, 0.002
    E = rho * g * h * L ** 3 / 0.1 * 12 / h ** 3
    nus = np.array([0.49, 0.495, 0.499])
    mixed = [-solve_static(StripModel.from_dimensions(L, h, nu=nu, density_kg_m3=rho, nx=10, ny=2),
                           E).tip_mm[1] for nu in nus]
    trend = np.polyval(np.polyfit(nus, mixed, 2), 0.4999)
    got = -solve_static(StripModel.from_dimensions(L, h, nu=0.4999, density_kg_m3=rho, nx=10, ny=2),
                        E).tip_mm[1]
    print(f"  locking, 10x2 mesh: mixed tip at nu=0.4999 vs its nu=0.49-0.499 trend: "
          f"{100 * (got / trend - 1):+.2e} %")
    for nu in (0.49, 0.4999):
        tips = {f: -solve_static(StripModel.from_dimensions(L, h, nu=nu, density_kg_m3=rho,
                                                            formulation=f, nx=10, ny=2), E).tip_mm[1]
                for f in ("mixed", "displacement")}
        print(f"  locking, 10x2 mesh, nu={nu}: displacement-only / mixed tip = "
              f"{tips['displacement'] / tips['mixed']:.3f}")
    L, h, nu, E = 0.1, 0.001, 0.3, 1.0e6
    EI = E * h ** 3 / (12 * (1 - nu ** 2))
    for load, w_ref, u_ref in ((1.0, 0.30172, 0.05643), (2.0, 0.49346, 0.16064)):
        st = solve_static(StripModel.from_dimensions(L, h, nu=nu, density_kg_m3=rho), E,
                          gravity=0.0, tip_load_N=[0.0, -load * EI / L ** 2])
        print(f"  tip load PL^2/EI={load}: w/L error {-st.tip_mm[1] * 1e-3 / L - w_ref:+.2e}, "
              f"u/L error {1 - st.tip_mm[0] * 1e-3 / L - u_ref:+.2e}")
    E = rho * g * L / 1e-4 / (1 - nu ** 2)
    st = solve_static(StripModel.from_dimensions(L, h, nu=nu, density_kg_m3=rho,
                                                 orientation="decay"), E)
    delta = rho * g * L ** 2 * (1 - nu ** 2) / (2 * E)
    print(f"  hanging bar stretch / linear bar theory - 1 = "
          f"{100 * ((-st.tip_mm[1] * 1e-3 - L) / delta - 1):+.3f} %")
    L, h = 0.1, 0.002
    for kappa, curl, tilt in ((5.0, 0.5, 0.0), (5.0, 0.0, 0.3), (10.0, -0.3, -0.2)):
        s = np.linspace(0.0, 1.0, 201)
        y = np.vstack([np.zeros_like(s), np.zeros_like(s), s, np.zeros_like(s)])
        sol = solve_bvp(lambda s, y: np.vstack([y[1], -kappa * (1 - s) * np.cos(y[0] + tilt),
                                                np.cos(y[0]), -np.sin(y[0])]),
                        lambda a, b: np.array([a[0], b[1] + curl, a[2], a[3]]), s, y,
                        tol=1e-8, max_nodes=100000)
        E = rho * g * h * L ** 3 / kappa * 12 * (1 - nu ** 2) / h ** 3
        st = solve_static(StripModel.from_dimensions(L, h, nu=nu, density_kg_m3=rho,
                                                     kappa0=curl / L), E, gravity_angle_rad=tilt)
        err = st.tip_mm * 1e-3 / L - sol.sol(1.0)[2:]
        print(f"  elastica kappa={kappa}, kappa0 L={curl}, tilt={tilt} rad: tip error "
              f"({100 * err[0]:+.3f}, {100 * err[1]:+.3f}) % of L")
    for plane in ("strain", "stress"):
        st = solve_static(StripModel.from_specimen(spec, plane=plane), E_THESIS)
        print(f"  Mold Star sag, plane {plane}, neo-Hookean: tip = "
              f"({st.tip_mm[0]:.2f}, {st.tip_mm[1]:.2f}) mm")
    st = solve_static(StripModel.from_specimen(spec, nx=22), E_THESIS)
    print(f"  Mold Star sag, uniform 22x2 mesh (no root grading): tip = "
          f"({st.tip_mm[0]:.2f}, {st.tip_mm[1]:.2f}) mm")
    st = solve_static(StripModel.from_specimen(spec, material="svk"), E_THESIS)
    print(f"  Mold Star sag, plane strain, SVK: tip = ({st.tip_mm[0]:.2f}, {st.tip_mm[1]:.2f}) mm")


if __name__ == "__main__":
    spec = static_section()
    if "--quick" not in sys.argv:
        verification_section(spec)
