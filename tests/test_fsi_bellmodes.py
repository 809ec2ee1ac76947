"""The bell's own time scales: dry modes (against a cantilever) and the ring-down fit."""
from pathlib import Path

import numpy as np
import pytest

from conftest import box_mesh
from matcal.errors import InputError
from matcal.fsi.bellmodes import dry_modes, ringdown_fit
from matcal.fsi.coupling import MonolithicFSI, SolidProperties
from matcal.fsi.fluid import FluidProperties

ROOT = Path(__file__).resolve().parents[1]
CENTRE = ROOT / "calibrations" / "moldstar30" / "damping" / "calibration.json"


def test_dry_modes_of_a_cantilever_match_beam_theory():
    """Plane-strain cantilever L = 0.2 m, h = 0.01 m (clamped at x = 0), water above it unused:
    first bending period 2 pi / (1.8751^2 sqrt(E' I / (rho A L^4))), E' = E / (1 - nu^2), within 2 %."""
    L, h, E, nu, rho = 0.2, 0.01, 1e6, 0.3, 1000.0
    tm = box_mesh(np.linspace(0, L, 41), np.linspace(0, 3 * h, 7), {"solid": (0, L, 0, h)})
    fsi = MonolithicFSI(tm, FluidProperties(1000.0, 1e-6), SolidProperties(E, nu, rho), {}, dt=1e-3)
    x = fsi.bv.doflocs
    held = fsi.solid_dofs[np.isclose(x[0, fsi.solid_dofs], 0.0)]
    dm = dry_modes(fsi, np.zeros(fsi.nv), held, 3)
    Ep = E / (1 - nu ** 2)
    w1 = 1.8751 ** 2 * np.sqrt(Ep * h ** 3 / 12 / (rho * h * L ** 4))
    assert dm.periods_s[0] == pytest.approx(2 * np.pi / w1, rel=0.02)
    assert dm.mass_kg == pytest.approx(rho * L * h, rel=1e-9)
    assert np.all(np.diff(dm.periods_s) < 0)


def test_dry_modes_refuse_an_unheld_body():
    tm = box_mesh(np.linspace(0, 0.2, 11), np.linspace(0, 0.03, 4), {"solid": (0, 0.2, 0, 0.01)})
    fsi = MonolithicFSI(tm, FluidProperties(1000.0, 1e-6), SolidProperties(1e6, 0.3, 1000.0), {}, dt=1e-3)
    with pytest.raises(InputError):
        dry_modes(fsi, np.zeros(fsi.nv), np.zeros(0, int), 2)


@pytest.mark.parametrize("period, zeta, noise", [(3.0, 0.15, 0.0), (1.2, 0.05, 0.0), (4.5, 0.3, 0.02)])
def test_ringdown_fit_recovers_period_and_damping(period, zeta, noise):
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, 6.0, 241)
    wn = 2 * np.pi / period
    wd = wn * np.sqrt(1 - zeta ** 2)
    x = -30.0 + 25.0 * np.exp(-zeta * wn * t) * np.cos(wd * t + 0.4) + noise * 25.0 * rng.standard_normal(t.size)
    fit = ringdown_fit(t + 0.5, x)
    tol = 1e-6 if noise == 0 else 0.03
    assert fit.natural_period_s == pytest.approx(period, rel=tol)
    assert fit.zeta == pytest.approx(zeta, rel=tol if noise == 0 else 0.15)
    assert fit.x_inf == pytest.approx(-30.0, abs=tol * 30 + (0.5 if noise else 0))


def test_ringdown_fit_intervals_cover_the_truth():
    """The 95 % intervals of zeta and the natural period hold the true values in most noisy draws
    (binomial: 20 draws at 95 % coverage give fewer than 16 with probability 3e-4)."""
    period, zeta = 2.0, 0.12
    t = np.linspace(0.0, 8.0, 161)
    wn = 2 * np.pi / period
    clean = 5.0 * np.exp(-zeta * wn * t) * np.cos(wn * np.sqrt(1 - zeta ** 2) * t + 0.3)
    hits_z = hits_t = 0
    for seed in range(20):
        x = clean + 0.1 * np.random.default_rng(seed).standard_normal(t.size)
        fit = ringdown_fit(t, x)
        hits_z += fit.zeta_ci95[0] <= zeta <= fit.zeta_ci95[1]
        hits_t += fit.natural_period_ci95[0] <= period <= fit.natural_period_ci95[1]
        assert fit.zeta_ci95[1] - fit.zeta_ci95[0] < 0.5 * zeta
    assert hits_z >= 16 and hits_t >= 16


def test_ringdown_fit_refuses_short_series():
    with pytest.raises(InputError, match="8"):
        ringdown_fit(np.arange(5.0), np.ones(5))


def test_six_fin_bell_is_slower_than_its_contraction_even_dry():
    """Solid only, rough mesh, rest shape: the six-fin bell's slowest mode (the margin swinging in
    and down) is slower than the default 0.5 s contraction and several times slower than the
    continuous isotropic shell's (docs/bell.md, why the bell lags)."""
    from matcal.fsi.cases import bell

    T = {}
    for law in ("homogenised", "isotropic"):
        setup = bell.BellSetup(solid_law=law)
        fsi, tm = bell.build(bell.solids_from_records(CENTRE, None, setup), "rough", setup)
        bell.preload(fsi, setup.preload_steps)
        held = np.concatenate(list(fsi.motion_dofs.values()) + [fsi.symmetry_dofs])
        dm = dry_modes(fsi, fsi.u, held, 2)
        nd = fsi.bv.nodal_dofs[:, tm.points["A"]]
        assert np.abs(dm.modes[nd, 0]).max() > 0.3 * np.abs(dm.modes[fsi.solid_dofs, 0]).max()
        T[law] = dm.periods_s[0]
    assert T["homogenised"] > 2 * bell.BellSetup().gait.contraction_s
    assert T["homogenised"] > 4 * T["isotropic"]
