"""Sparse direct backends of the FSI solver: same solutions, same FSI steps, clear errors."""
import numpy as np
import pytest
import scipy.sparse as sp

from matcal.errors import InputError
from matcal.fsi import linsolve
from matcal.fsi.coupling import MonolithicFSI, SolidProperties
from matcal.fsi.fluid import FluidProperties
from matcal.fsi.meshing import FinGeometry, fin_tank

needs_pardiso = pytest.mark.skipif(not linsolve.pardiso_available(), reason="pypardiso not installed")
BACKENDS = ["superlu", pytest.param("pardiso", marks=needs_pardiso)]
GEOM = FinGeometry(free_length=0.05, tank=(-0.04, 0.09, -0.05, 0.05))


def _saddle(n=300, m=60, seed=0):
    """A non-symmetric saddle-point matrix [[A, B], [B^T, 0]] like a Taylor-Hood Newton matrix."""
    rng = np.random.default_rng(seed)
    A = sp.random(n, n, density=0.02, random_state=rng) + sp.diags(4.0 + rng.random(n))
    B = sp.random(n, m, density=0.05, random_state=rng) + sp.eye(n, m)
    return sp.bmat([[A, B], [B.T, None]], format="csc")


@pytest.mark.parametrize("backend", BACKENDS)
def test_factorisation_solves_saddle_point_system(backend):
    K = _saddle()
    x = np.random.default_rng(1).standard_normal(K.shape[0])
    lu = linsolve.factorize(K, backend)
    assert lu.backend == backend
    np.testing.assert_allclose(lu.solve(K @ x), x, rtol=0, atol=1e-9 * np.abs(x).max())
    np.testing.assert_allclose(lu.solve(K @ (2 * x)), 2 * x, rtol=0, atol=1e-9 * np.abs(x).max())  # reused


@needs_pardiso
@pytest.mark.parametrize("threads", ["1", "2"])
def test_pardiso_thread_count_from_the_environment(monkeypatch, threads):
    """MATCAL_PARDISO_THREADS sets MKL's thread count at the first factorisation; the solution is the same."""
    K = _saddle()
    x = np.random.default_rng(2).standard_normal(K.shape[0])
    monkeypatch.setattr(linsolve, "_MKL_THREADS_SET", False)
    monkeypatch.setenv("MATCAL_PARDISO_THREADS", threads)
    lu = linsolve.factorize(K, "pardiso")
    assert lu._ps.libmkl.MKL_Get_Max_Threads() == int(threads)
    np.testing.assert_allclose(lu.solve(K @ x), x, rtol=0, atol=1e-9 * np.abs(x).max())
    monkeypatch.setattr(linsolve, "_MKL_THREADS_SET", False)
    monkeypatch.setenv("MATCAL_PARDISO_THREADS", "0")
    with pytest.raises(InputError, match="MATCAL_PARDISO_THREADS"):
        linsolve.factorize(K, "pardiso")
    monkeypatch.setattr(linsolve, "_MKL_THREADS_SET", False)
    monkeypatch.delenv("MATCAL_PARDISO_THREADS")
    linsolve.factorize(K, "pardiso")
    assert lu._ps.libmkl.MKL_Get_Max_Threads() == 1  # the default


def test_backend_names_and_environment(monkeypatch):
    monkeypatch.setenv("MATCAL_SPARSE_SOLVER", "superlu")
    assert linsolve.resolve_backend() == "superlu"
    monkeypatch.setenv("MATCAL_SPARSE_SOLVER", "auto")
    assert linsolve.resolve_backend() == ("pardiso" if linsolve.pardiso_available() else "superlu")
    with pytest.raises(InputError, match="sparse solver must be one of"):
        linsolve.resolve_backend("umfpak")
    if not linsolve.pardiso_available():
        with pytest.raises(InputError, match="needs the pypardiso package"):
            linsolve.resolve_backend("pardiso")


@pytest.fixture(scope="module")
def strip_tank():
    return fin_tank(GEOM, h_fin=0.0025, h_far=0.015)


@pytest.fixture(scope="module")
def superlu_strip(strip_tank):
    return _released_strip(strip_tank, "superlu")


def _released_strip(tm, backend):
    still = lambda t, X: (np.zeros_like(X), np.zeros_like(X))  # noqa: E731
    fsi = MonolithicFSI(tm, FluidProperties(1000.0, 1e-6), SolidProperties(2e5, 0.4, 1000.0),
                        {n: still for n in ("walls", "open", "connector", "clamp")}, dt=0.008, theta=0.5,
                        pin_pressure=True, solver=backend)
    sd = fsi.solid_dofs
    ax = sd[sd % 2 == 1]
    fsi.v[ax] = 0.5 * (fsi.bv.doflocs[0, ax] / GEOM.free_length) ** 2
    fsi.vo[:] = fsi.v
    for _ in range(4):
        fsi.step()
    return fsi


@needs_pardiso
def test_fsi_steps_agree_between_backends(strip_tank, superlu_strip):
    """Four steps of a strip released at 0.5 m/s tip speed in water: the same state with either
    solver, to the Newton tolerance (rtol 1e-7 on |dv|)."""
    a, b = superlu_strip, _released_strip(strip_tank, "pardiso")
    assert (a.solver, b.solver) == ("superlu", "pardiso")
    vmax = np.abs(a.v).max()
    assert vmax > 0.1  # the strip moves: the comparison is not of two zero fields
    np.testing.assert_allclose(b.v, a.v, rtol=0, atol=1e-5 * vmax)
    np.testing.assert_allclose(b.u, a.u, rtol=0, atol=1e-5 * np.abs(a.u).max())
    np.testing.assert_allclose(b.p, a.p, rtol=0, atol=1e-4 * np.abs(a.p).max())


def test_timing_counts_the_work(superlu_strip):
    tm = superlu_strip.timing
    assert tm["factorizations"] >= 1 and tm["solves"] >= 4 and tm["residuals"] >= tm["solves"]
    assert all(tm[k] > 0 for k in ("assembly", "factorize", "solve", "mesh"))
