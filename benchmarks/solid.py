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
    levels = [kappa]
    while levels[-1] > 5.0:
        levels.append(levels[-1] / 2)
    for k in reversed(levels):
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
    for h in (0.001, 0.0005):
        L, nu, kappa = 0.1, 0.3, 400.0
        E = rho * g * h * L ** 3 / kappa * 12 * (1 - nu ** 2) / h ** 3
        st = solve_static(StripModel.from_dimensions(L, h, nu=nu, density_kg_m3=rho), E)
        err = st.tip_mm * 1e-3 / L - elastica_floor(kappa)
        print(f"  heavy elastica kappa=400, L/h={L / h:.0f}: tip error (x, y) = "
              f"({100 * err[0]:+.3f}, {100 * err[1]:+.3f}) % of L")
    r, mu, nu = 0.05, 0.5e6, 0.4
    for nx, ny in ((35, 2), (70, 4)):
        m = StripModel.from_dimensions(0.35, 0.02, nu=nu, density_kg_m3=1000.0, material="svk",
                                       nx=nx, ny=ny,
                                       clamp_edge=lambda Y: np.sqrt(r ** 2 - Y ** 2) - r)
        u = solve_static(m, 2 * mu * (1 + nu), gravity=2.0).tip_mm * 1e-3 - [0.35, 0.0]
        print(f"  Turek-Hron CSM1 {nx}x{ny}: ux = {u[0] * 1e3:.4f} mm ({100 * (u[0] / -7.187e-3 - 1):+.2f} %),"
              f" uy = {u[1] * 1e3:.3f} mm ({100 * (u[1] / -66.10e-3 - 1):+.2f} %)")
    for nx, ny in ((35, 2), (70, 4)):
        m = StripModel.from_dimensions(0.35, 0.02, nu=nu, density_kg_m3=1000.0, material="svk",
                                       nx=nx, ny=ny,
                                       clamp_edge=lambda Y: np.sqrt(r ** 2 - Y ** 2) - r)
        u = solve_static(m, 2 * 2.0e6 * (1 + nu), gravity=2.0).tip_mm * 1e-3 - [0.35, 0.0]
        print(f"  Turek-Hron CSM2 {nx}x{ny}: ux = {u[0] * 1e3:.4f} mm ({100 * (u[0] / -0.469e-3 - 1):+.2f} %),"
              f" uy = {u[1] * 1e3:.3f} mm ({100 * (u[1] / -16.97e-3 - 1):+.2f} %)")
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
    model = StripModel.from_specimen(spec)
    st = solve_static(model, E_THESIS)
    hi = solve_static(model, E_THESIS * 1.001, warm=st)
    lo = solve_static(model, E_THESIS * 0.999, warm=st)
    fd = (hi.tip_mm - lo.tip_mm) / (0.002 * E_THESIS)
    print(f"  dtip/dE vs central difference (dE = 0.1 %): relative error "
          f"{np.linalg.norm(st.dtip_dE - fd) / np.linalg.norm(fd):.1e}")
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


# ============================================================ modal and transient
# (section of matcal.solid.modal / transient; run: python benchmarks/solid.py)
import sys  # noqa: E402  (re-imports are harmless: this section is self-contained)

import numpy as np  # noqa: E402

def _timed(fn, *args, **kw):
    """(result, wall s, CPU s) of one call."""
    import time

    t0, c0 = time.perf_counter(), time.process_time()
    out = fn(*args, **kw)
    return out, time.perf_counter() - t0, time.process_time() - c0


def _peak_rss_mb() -> float:
    """High-water resident memory of this process so far, MB (Linux ru_maxrss is kB)."""
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def bench_modal_transient():
    """3 modes and 1 s of decay of the Mold Star 30 95 mm hanging strip (E = 1 MPa)."""
    from matcal.solid import KelvinVoigt, StripModel, modal_analysis, simulate_decay

    model = StripModel.from_specimen(_decay95())
    modal_analysis(model, 1.0e6, 1)                     # warm-up (imports, caches)
    rss0 = _peak_rss_mb()
    mo, wall, cpu = _timed(modal_analysis, model, 1.0e6, 3)
    print(f"modal, 3 modes ({model.n_dofs} dofs, static solve included): wall {wall:.3f} s, "
          f"CPU {cpu:.3f} s, process peak RSS {_peak_rss_mb():.0f} MB (+{_peak_rss_mb() - rss0:.1f});"
          f" target 1 s -> wall/target {wall / 1.0:.2f}")
    print(f"  periods {', '.join(f'{T:.4f}' for T in mo.periods_s)} s, material share "
          f"{', '.join(f'{s:.3f}' for s in mo.material_share)}")
    rss0 = _peak_rss_mb()
    dec, wall, cpu = _timed(simulate_decay, model, 1.0e6, KelvinVoigt(0.0064),
                            release_mm=10.0, duration_s=1.0)
    n = len(dec.t_s) - 1
    print(f"decay, 1 s (Kelvin-Voigt tau 6.4 ms, {n} steps of {dec.dt_s * 1e3:.2f} ms = T1/60, "
          f"{dec.newton_iterations.mean():.2f} Newton its/step): wall {wall:.2f} s, CPU {cpu:.2f} s, "
          f"process peak RSS {_peak_rss_mb():.0f} MB (+{_peak_rss_mb() - rss0:.1f}); "
          f"target 30 s -> wall/target {wall / 30.0:.2f}")


def bench_decay_dt():
    """Accuracy of the decay vs time step: damped period and zeta, Kelvin-Voigt tau = 6.4 ms."""
    from matcal.solid import KelvinVoigt, StripModel, modal_analysis, simulate_decay
    from matcal.solid.damping import modal_damping_ratio

    model = StripModel.from_specimen(_decay95())
    mo = modal_analysis(model, 1.0e6, 2)
    kv = KelvinVoigt(0.0064)
    zp = float(modal_damping_ratio(kv, mo.omega[0], mo.material_share[0]))
    print(f"decay vs dt (1.5 s, 10 mm release): modal T1 {mo.periods_s[0]:.5f} s, "
          f"predicted zeta {zp:.6f}")
    for n in (40, 60, 80, 160):
        dec, wall, cpu = _timed(simulate_decay, model, 1.0e6, kv, release_mm=10.0,
                                duration_s=1.5, dt_s=mo.periods_s[0] / n)
        zeta, wd = _fit_two_modes(dec.t_s, dec.tip_mm[:, 0], mo.omega[0], mo.omega[1])
        print(f"  dt = T1/{n:<3d}: damped period {2 * np.pi / wd:.5f} s, zeta {zeta:.6f} "
              f"({(zeta / zp - 1) * 100:+.2f} % vs prediction), CPU {cpu:.1f} s")
    dec = simulate_decay(model, 1.0e6, None, release_mm=10.0, duration_s=2.0)
    zeta, _ = _fit_two_modes(dec.t_s, dec.tip_mm[:, 0], mo.omega[0], mo.omega[1])
    print(f"  numerical damping, no damping model, rho_inf = 0.9, dt = T1/60, 2 s: zeta {zeta:.1e}")


def verify_modal_transient():
    """Figures of the docs/solid.md verification rows (modal, transient, damping)."""
    from scipy.special import jn_zeros

    from matcal.solid import (KelvinVoigt, Maxwell, Rayleigh, StripModel, integrate,
                              modal_analysis, simulate_decay, strip_system)
    from matcal.solid.damping import complex_modal_frequency
    from matcal.solid.transient import GeneralizedAlpha

    rho, nu, L, h, E = 1120.0, 0.49, 0.095, 2.1e-3, 1.0e6
    m = StripModel.from_dimensions(L, h, nu=nu, density_kg_m3=rho, orientation="decay")
    c = np.sqrt(E / (1 - nu ** 2) * h ** 3 / 12 / (rho * h * L ** 4)) / (2 * np.pi)
    b = modal_analysis(m, E, 2, prestress=False)
    g01 = modal_analysis(m, E, 1, gravity=0.01)
    x = m.s_mm / m.s_mm[-1]
    bl, sig = 1.87510407, 0.734095514
    phi = np.cosh(bl * x) - np.cos(bl * x) - sig * (np.sinh(bl * x) - np.sin(bl * x))
    lat = b.shapes_mm[0, :, 0]
    print(f"clamped-free (g = 0): f1/f_EB {b.frequencies_hz[0] / (3.5160 * c):.5f}, "
          f"f2/f_EB {b.frequencies_hz[1] / (22.0345 * c):.5f}, g = 0.01: f1/f_EB "
          f"{g01.frequencies_hz[0] / (3.5160 * c):.5f}; mode-1 shape max deviation "
          f"{np.max(np.abs(lat / lat[-1] - phi / phi[-1])):.1e}")
    _verify_linear_mixed()
    hh = 0.25e-3
    m2 = StripModel.from_dimensions(L, hh, nu=nu, density_kg_m3=rho, orientation="decay",
                                    element_size_m=2 * hh)
    f_chain = jn_zeros(0, 1)[0] / 2 * np.sqrt(9.81 / L) / (2 * np.pi)
    Es = np.array([1e7, 3e6, 1e6, 3e5])
    r = np.array([modal_analysis(m2, e, 1).frequencies_hz[0] for e in Es]) / f_chain
    k = 12 * rho * 9.81 * L ** 3 / (Es / (1 - nu ** 2) * hh ** 2)
    c0 = np.linalg.lstsq(np.stack([np.ones(4), k ** -0.5, 1 / k], 1), r, rcond=None)[0][0]
    print(f"hanging chain (h = 0.25 mm): kappa {np.round(k).astype(int).tolist()} -> f1/f_chain "
          f"{np.round(r, 4).tolist()}, extrapolated {c0:.4f}")
    model = StripModel.from_specimen(_decay95())
    mo = modal_analysis(model, E, 2)
    for dmp, dur in ((Rayleigh(0.5, 0.01), 1.0), (KelvinVoigt(0.0064), 1.3),
                     (Maxwell(((0.5, 0.01),)), 1.3)):
        dec = simulate_decay(model, E, dmp, release_mm=10.0, duration_s=dur)
        zeta, _ = _fit_two_modes(dec.t_s, dec.tip_mm[:, 0], mo.omega[0], mo.omega[1])
        if isinstance(dmp, Rayleigh):
            zp = dmp.alpha / (2 * mo.omega[0]) + dmp.beta * mo.material_share[0] * mo.omega[0] / 2
        else:
            lam = complex_modal_frequency(dmp, mo.omega[:1], mo.material_share[:1])[0]
            zp = lam.imag / abs(lam)
        print(f"strip decay {dmp}: zeta {zeta:.6f} vs modal prediction {zp:.6f} "
              f"({(zeta / zp - 1) * 100:+.2f} %)")
    nu3, mu3 = 0.4, 0.5e6
    flag = StripModel.from_dimensions(0.35, 0.02, nu=nu3, density_kg_m3=1000.0, material="svk",
                                      nx=40, ny=4)
    T = 1 / 1.0995
    tip = np.searchsorted(flag.free_dofs, flag.tip_dofs)
    res, wall, cpu = _timed(integrate, strip_system(flag, 2 * mu3 * (1 + nu3), gravity=2.0),
                            np.zeros(len(flag.free_dofs)), dt_s=T / 100,
                            n_steps=int(np.ceil(5.0 * 100 / T)), scheme=GeneralizedAlpha(1.0),
                            observe=lambda x: x[tip])
    late = res.t_s > 2 * T
    vals = []
    for u in res.observed[late].T:
        vals += [(u.max() + u.min()) / 2, (u.max() - u.min()) / 2]
    z = res.observed[late, 1] - vals[2]
    t = res.t_s[late]
    up = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))
    f = 1 / np.mean(np.diff(t[up] - z[up] * (t[up + 1] - t[up]) / (z[up + 1] - z[up])))
    ref = np.array([-14.305e-3, 14.305e-3, -63.607e-3, 65.160e-3])
    err = (np.array(vals) / ref - 1) * 100
    print(f"CSM3 ({flag.n_dofs} dofs, dt = T/100, rho_inf = 1, {len(res.t_s) - 1} steps, "
          f"CPU {cpu:.0f} s): ux {vals[0] * 1e3:.3f} +- {vals[1] * 1e3:.3f} mm "
          f"({err[0]:+.2f} %, {err[1]:+.2f} %), uy {vals[2] * 1e3:.3f} +- {vals[3] * 1e3:.3f} mm "
          f"({err[2]:+.2f} %, {err[3]:+.2f} %), f {f:.4f} Hz ({(f / 1.0995 - 1) * 100:+.2f} %)")


def _verify_linear_mixed():
    """Saddle eigen-solve and damped decays of the tests' linear mixed P2/P1 strip."""
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from test_solid_transient import (_predicted_zeta, dense_modes, fit_damped,
                                      linear_mixed_strip, start_in_mode)

    from matcal.solid import KelvinVoigt, Maxwell, Rayleigh, eigenmodes, integrate

    system, Km, Kg = linear_mixed_strip(geo=300.0, nx=8)
    w_ref, _, _ = dense_modes(system, Km, Kg, k=3)
    w, _, _ = eigenmodes(Km, Kg, system.mass, system.dynamic, 3)
    print(f"saddle eigen-solve vs dense condensed: max rel. difference "
          f"{np.max(np.abs(w / w_ref - 1)):.1e}")
    system, Km, Kg = linear_mixed_strip(geo=200.0, nx=10)
    w, s, V = dense_modes(system, Km, Kg)
    x0 = start_in_mode(system, Km, Kg, V)
    tip = int(np.argmax(np.abs(x0) * system.dynamic))
    for dmp in (Rayleigh(0.5, 0.002), KelvinVoigt(0.004), Maxwell(((0.3, 0.01),))):
        res = integrate(system, x0, dt_s=2 * np.pi / w[0] / 60, n_steps=300, damping=dmp,
                        observe=lambda x: x[tip])
        sg, wd = fit_damped(res.t_s, res.observed, w[0])
        zp = _predicted_zeta(dmp, w[0], s[0])
        print(f"linear mixed strip (share {s[0]:.3f}) {dmp}: zeta {sg / np.hypot(sg, wd):.6f} "
              f"vs {zp:.6f} ({(sg / np.hypot(sg, wd) / zp - 1) * 100:+.2f} %)")


def _decay95():
    from pathlib import Path

    from matcal.specimen import load_specimen
    return load_specimen(Path(__file__).resolve().parents[1] / "data" / "specimens"
                         / "moldstar30_decay95.toml")


def _fit_two_modes(t, y, w1, w2):
    """Two damped sinusoids + offset by least squares; (zeta_1, damped omega_1)."""
    from scipy.optimize import least_squares

    def resid(p):
        A, s, wd, ph, c, B, s2, wd2, ph2 = p
        return (A * np.exp(-s * t) * np.cos(wd * t + ph) + c
                + B * np.exp(-s2 * t) * np.cos(wd2 * t + ph2) - y)
    p = least_squares(resid, [y[0], 0.5, w1, 0, 0, 0.1 * y[0], 1.0, w2, 0], x_scale="jac").x
    return p[1] / np.hypot(p[1], p[2]), p[2]


if __name__ == "__main__":
    bench_modal_transient()
    if "--quick" not in sys.argv:
        bench_decay_dt()
        verify_modal_transient()
