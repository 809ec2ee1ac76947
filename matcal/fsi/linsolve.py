"""Sparse direct factorisation of the FSI Newton matrices, with a choice of backend.

Two backends give the same solutions to round-off:

* ``"superlu"`` — :func:`scipy.sparse.linalg.splu` (always available);
* ``"pardiso"`` — MKL PARDISO through the optional ``pypardiso`` package
  (``pip install matcal[fast]``): METIS ordering, far less fill on the
  Taylor–Hood saddle-point matrices, hence faster factorisations and solves.

``"auto"`` (the default) takes PARDISO when ``pypardiso`` imports and its MKL
library loads, SuperLU otherwise. The environment variable
``MATCAL_SPARSE_SOLVER`` (``auto``, ``superlu`` or ``pardiso``) overrides the
default of every solver built without an explicit backend.

PARDISO runs on one thread unless ``MATCAL_PARDISO_THREADS`` says otherwise
(read once, when the first PARDISO factorisation is made). With gmsh's GNU
OpenMP runtime in the same process, MKL's waiting threads spin: a back-solve
of the coarse swimming bell took 76-92 ms of process CPU on two threads
against 20 ms on one, the factorisation 0.7 s against 0.5 s (docs/fsi.md,
Speed); one thread also makes the results independent of the machine's
core count.
"""
from __future__ import annotations

import os

import numpy as np
import scipy.sparse as sp

from ..errors import InputError

__all__ = ["BACKENDS", "Factorized", "factorize", "pardiso_available", "resolve_backend"]

BACKENDS = ("auto", "superlu", "pardiso")
_PARDISO = None  # cached (ok: bool); set by pardiso_available()
_MKL_THREADS_SET = False


def _mkl_threads(libmkl) -> None:
    """Set MKL's thread count once per process (``MATCAL_PARDISO_THREADS``, default 1)."""
    global _MKL_THREADS_SET
    if _MKL_THREADS_SET:
        return
    import ctypes

    raw = os.environ.get("MATCAL_PARDISO_THREADS", "1").strip()
    if not raw.isdigit() or int(raw) < 1:
        raise InputError(f"MATCAL_PARDISO_THREADS must be a positive integer, got {raw!r}")
    libmkl.MKL_Set_Num_Threads(ctypes.c_int(int(raw)))
    _MKL_THREADS_SET = True


def pardiso_available() -> bool:
    """True when ``pypardiso`` imports and finds its MKL library."""
    global _PARDISO
    if _PARDISO is None:
        try:
            import pypardiso

            pypardiso.PyPardisoSolver()
            _PARDISO = True
        except Exception:  # ImportError, or MKL missing (pypardiso raises ImportError/OSError)
            _PARDISO = False
    return _PARDISO


def resolve_backend(backend: str | None = None) -> str:
    """The concrete backend (``"superlu"`` or ``"pardiso"``) for a requested one.

    Parameters
    ----------
    backend : {"auto", "superlu", "pardiso"} or None
        None: ``MATCAL_SPARSE_SOLVER`` or ``"auto"``.

    Raises
    ------
    InputError
        Unknown name, or ``"pardiso"`` asked for without ``pypardiso``.
    """
    name = backend if backend is not None else os.environ.get("MATCAL_SPARSE_SOLVER", "auto")
    name = str(name).strip().lower()
    if name not in BACKENDS:
        raise InputError(f"sparse solver must be one of {list(BACKENDS)}, got {name!r}")
    if name == "auto":
        return "pardiso" if pardiso_available() else "superlu"
    if name == "pardiso" and not pardiso_available():
        raise InputError("sparse solver 'pardiso' needs the pypardiso package (pip install matcal[fast])")
    return name


class Factorized:
    """LU factors of one square sparse matrix; :meth:`solve` applies its inverse.

    Parameters
    ----------
    A : (n, n) sparse matrix
    backend : {"superlu", "pardiso"}
    """

    def __init__(self, A, backend: str):
        self.backend = backend
        self.shape = A.shape
        if backend == "pardiso":
            import pypardiso

            self._A = sp.csr_matrix(A, dtype=np.float64)
            self._A.sort_indices()
            self._ps = pypardiso.PyPardisoSolver(mtype=11)  # real non-symmetric
            _mkl_threads(self._ps.libmkl)
            self._ps.set_iparm(8, 0)  # refine only after perturbed pivots (Newton corrects the rest)
            self._ps.factorize(self._A)
        else:
            from scipy.sparse.linalg import splu

            self._lu = splu(sp.csc_matrix(A))

    def solve(self, b: np.ndarray) -> np.ndarray:
        """x with A x = b, (n,) in and out."""
        b = np.asarray(b, dtype=np.float64)
        if self.backend == "pardiso":
            ps, rhs = self._ps, np.asfortranarray(b.reshape(-1, 1))
            call = getattr(ps, "_call_pardiso", None)
            if call is None:  # another pypardiso: its public solve (re-checks the matrix first)
                return np.asarray(ps.solve(self._A, rhs)).reshape(b.shape)
            ps.set_phase(33)  # solve with the stored factors
            return np.asarray(call(self._A, rhs)).reshape(b.shape)
        return self._lu.solve(b)

    def free(self) -> None:
        """Release the PARDISO memory now (SuperLU's goes with the object)."""
        if self.backend == "pardiso" and getattr(self, "_ps", None) is not None:
            self._ps.free_memory(everything=True)
            self._ps = None

    def __del__(self):
        try:
            self.free()
        except Exception:  # interpreter shutdown: the library may be gone already
            pass


def factorize(A, backend: str | None = None) -> Factorized:
    """Factorise ``A`` with the resolved backend (:func:`resolve_backend`)."""
    return Factorized(A, resolve_backend(backend))
