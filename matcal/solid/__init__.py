"""matcal.solid — large-deformation finite-element model of a clamped strip (scikit-fem).

Static (this package's core) plus, when present, modal and transient analysis
built on the same :class:`StripModel`. See docs/solid.md and docs/internals.md.
"""
from __future__ import annotations

from importlib import import_module

from .materials import MATERIALS, make_law, neo_hookean, saint_venant_kirchhoff, unit_constants
from .mesh import StripMesh, strip_mesh
from .model import FORMULATIONS, ORIENTATIONS, State, StripModel
from .static import StaticResult, newton, solve_static

__all__ = ["StripModel", "State", "StaticResult", "solve_static", "newton", "StripMesh",
           "strip_mesh", "neo_hookean", "saint_venant_kirchhoff", "unit_constants",
           "make_law", "MATERIALS", "FORMULATIONS", "ORIENTATIONS"]

# Names provided by sibling modules (modal, transient, damping); imported on
# first access so that this package imports even while they are being built.
_LAZY = {
    "modal_analysis": "modal", "ModalResult": "modal",
    "simulate_decay": "transient", "DecayResult": "transient",
    "Rayleigh": "damping", "KelvinVoigt": "damping", "Maxwell": "damping",
}


def __getattr__(name):
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'matcal.solid' has no attribute {name!r}")
    return getattr(import_module(f".{mod}", __name__), name)

# --- modal / transient / damping: further public names (modules modal.py,
# --- transient.py, damping.py), also imported on first access.
_LAZY.update({
    "eigenmodes": "modal",
    "integrate": "transient", "MechanicalSystem": "transient",
    "GeneralizedAlpha": "transient", "TransientResult": "transient",
    "strip_system": "transient",
    "modal_damping_ratio": "damping", "complex_modal_frequency": "damping",
    "complex_modulus_ratio": "damping", "parse_maxwell": "damping",
})
__all__ += [name for name in _LAZY if name not in __all__]
