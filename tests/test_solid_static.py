"""Static strip solve: sensitivities, warm starts, loads, bad input."""
from __future__ import annotations

import numpy as np
import pytest

from matcal.errors import ConvergenceError, InputError
from matcal.solid import StripModel, solve_static
from conftest import make_specimen


@pytest.fixture(scope="module")
def sag_model():
    return StripModel.from_specimen(make_specimen("sag"))


@pytest.fixture(scope="module")
def sag_1mpa(sag_model):
    return solve_static(sag_model, 1.0e6)


def test_dE_matches_central_difference(sag_model, sag_1mpa):
    E, dE = 1.0e6, 1.0e3
    hi = solve_static(sag_model, E + dE, warm=sag_1mpa)
    lo = solve_static(sag_model, E - dE, warm=sag_1mpa)
    fd_tip = (hi.tip_mm - lo.tip_mm) / (2 * dE)
    fd_cl = (hi.centerline_mm - lo.centerline_mm) / (2 * dE)
    assert np.linalg.norm(sag_1mpa.dtip_dE - fd_tip) < 1e-3 * np.linalg.norm(fd_tip)
    assert np.abs(sag_1mpa.dcenterline_dE - fd_cl).max() < 1e-3 * np.abs(fd_cl).max()


def test_warm_start_is_a_few_newton_steps(sag_model, sag_1mpa):
    st = solve_static(sag_model, 1.05e6, warm=sag_1mpa)
    assert st.n_newton <= 4
    cold = solve_static(sag_model, 1.05e6)
    np.testing.assert_allclose(st.tip_mm, cold.tip_mm, atol=1e-6)


def test_result_frame_and_shapes(sag_model, sag_1mpa):
    st = sag_1mpa
    n = st.s_mm.size
    assert st.centerline_mm.shape == (n, 2) and st.dcenterline_dE.shape == (n, 2)
    np.testing.assert_allclose(st.centerline_mm[0], [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(st.s_mm[[0, -1]], [0.0, 88.3])
    assert st.tip_mm[1] < 0 and 0 < st.tip_mm[0] < 88.3     # sags down, away from the clamp
    assert st.dtip_dE[1] > 0                                  # stiffer -> higher tip
    assert st.load_fraction == 1.0


@pytest.mark.parametrize("E", [0.0, -1.0, float("nan"), "abc"])
def test_bad_modulus(sag_model, E):
    with pytest.raises(InputError, match="E must be"):
        solve_static(sag_model, E)


def test_bad_inputs(sag_model):
    with pytest.raises(InputError, match="gravity"):
        solve_static(sag_model, 1e6, gravity=-1.0)
    with pytest.raises(InputError, match="tip_load_N"):
        solve_static(sag_model, 1e6, tip_load_N=[1.0])
    with pytest.raises(InputError, match="effect 'creep'"):
        solve_static(sag_model, 1e6, effects={"creep": 1.0})
    with pytest.raises(InputError, match="material"):
        StripModel.from_specimen(make_specimen("sag"), material="mooney")
    with pytest.raises(InputError, match="formulation"):
        StripModel.from_specimen(make_specimen("sag"), formulation="hybrid")
    with pytest.raises(InputError, match="plane"):
        StripModel.from_specimen(make_specimen("sag"), plane="shell")
    with pytest.raises(InputError, match="element size"):
        StripModel.from_specimen(make_specimen("sag"), element_size_mm=-1.0)


def test_nonconvergence_reports_load_fraction():
    # A very soft, very long strip under a huge tip load: the load stepping stalls.
    model = StripModel.from_dimensions(1.0, 0.001, nu=0.3, density_kg_m3=1000.0, nx=4)
    with pytest.raises(ConvergenceError, match=r"last converged load fraction \d\.\d{4}"):
        solve_static(model, 1.0, tip_load_N=[0.0, -1e6])
