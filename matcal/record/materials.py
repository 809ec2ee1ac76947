"""The one material boundary: a calibration record -> material and damping objects.

Everything that simulates with a record, tabulates its parameters or
changes its material goes through this module; nothing else reads
``parameters.E`` or converts alpha/beta/tau/Maxwell parameters.

- :func:`record_parameters`: every parameter as a :class:`Quantity`
  (value, unit, stderr, ci95, fixed) -- the one reader of ``parameters``.
- :func:`material_from_record`: :class:`RecordMaterial` -- E, Poisson
  ratio, density, the law, and the damping as a
  :mod:`matcal.solid.damping` object (Rayleigh / KelvinVoigt / Maxwell);
  unpacks as ``E, nu, rho, damping`` (the damping as a plain dict).
- :func:`override_material`: a copy of a record with E, nu, rho or the
  damping replaced (what a parameter sweep changes), still a valid record.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Mapping

from ..errors import InputError
from .schema import validate_record

__all__ = ["Quantity", "record_parameters", "RecordMaterial", "material_from_record",
           "override_material", "OVERRIDES", "FSI_LAWS"]

#: material laws the FSI solid implements (anything else runs as neo-Hookean)
FSI_LAWS = ("neo-hookean", "svk")

#: what :func:`override_material` can change, with its unit
OVERRIDES = {"E": "Pa", "nu": "1", "rho": "kg/m^3", "alpha": "1/s", "beta": "s", "tau": "s"}


@dataclass(frozen=True)
class Quantity:
    """One record parameter: value and unit, 1-sigma stderr and 95 % interval (None: not measured)."""

    value: float
    unit: str = ""
    stderr: float | None = None
    ci95: tuple | None = None
    fixed: bool = False


def record_parameters(rec: Mapping) -> dict:
    """``{name: Quantity}`` of a record's ``parameters`` block (in record order)."""
    out = {}
    for name, p in (rec.get("parameters") or {}).items():
        if not isinstance(p, Mapping) or p.get("value") is None:
            continue
        ci = p.get("ci95")
        out[name] = Quantity(float(p["value"]), str(p.get("unit") or ""),
                             None if p.get("stderr") is None else float(p["stderr"]),
                             None if ci is None else (float(ci[0]), float(ci[1])),
                             bool(p.get("fixed", False)))
    return out


def _damping_dict(model: str | None, params: dict) -> dict | None:
    if model is None:
        return None
    wanted = {"rayleigh": lambda n: n in ("alpha", "beta"),
              "kelvin-voigt": lambda n: n == "tau",
              "maxwell": lambda n: n.startswith(("G_", "tau_"))}[model]
    out = {"model": model}
    out.update({n: q.value for n, q in params.items() if wanted(n)})
    return out


@dataclass(frozen=True)
class RecordMaterial:
    """What a simulation needs from a record (unpacks as ``E, nu, rho, damping``).

    Attributes
    ----------
    E : float, Pa
    nu : float                 Poisson ratio
    rho : float, kg/m^3
    damping : dict or None     ``{"model": "rayleigh", "alpha": .., "beta": ..}``
                               (``"kelvin-voigt"``: ``tau``; ``"maxwell"``: ``G_i``/``tau_i``), SI
    law : str                  the record's material law (``model.material``)
    damping_model : Rayleigh, KelvinVoigt, Maxwell or None (matcal.solid.damping)
    parameters : dict name -> Quantity   units, stderr and ci95 of every parameter
    name : str                 the specimen's material name
    """

    E: float
    nu: float
    rho: float
    damping: dict | None
    law: str = "neo-hookean"
    damping_model: object = None
    parameters: dict = field(default_factory=dict)
    name: str = ""

    def __iter__(self):
        return iter((self.E, self.nu, self.rho, self.damping))

    @property
    def fsi_law(self) -> str:
        """The law the FSI solid runs: the record's if it implements it, else neo-Hookean."""
        return self.law if self.law in FSI_LAWS else "neo-hookean"


def material_from_record(rec: Mapping) -> RecordMaterial:
    """E (Pa), Poisson ratio, density (kg/m^3), law and damping of a record.

    Raises
    ------
    InputError
        The record fails its schema, has no specimen (measurement only), no
        parameter E, or unusable values (E <= 0, rho <= 0, nu outside (-1, 0.5)).
    """
    from ..solid.damping import from_parameters

    validate_record(rec)
    if rec["specimen"] is None:
        raise InputError("calibration record has no specimen (measurement only): "
                         "no material to simulate")
    params = record_parameters(rec)
    if "E" not in params:
        raise InputError("calibration record has no parameters.E")
    mat = rec["specimen"]["material"]
    E, nu, rho = params["E"].value, float(mat["poisson"]), float(mat["density_kg_m3"])
    if not (E > 0 and rho > 0 and -1 < nu < 0.5):
        raise InputError(f"calibration record: unusable material E={E} nu={nu} rho={rho}")
    damping = _damping_dict(rec["model"]["damping"], params)
    return RecordMaterial(E, nu, rho, damping, str(rec["model"].get("material") or "neo-hookean"),
                          from_parameters(damping and damping["model"], damping or {}, E), params,
                          str(mat.get("name", "")))


def _fixed(value: float, unit: str) -> dict:
    return {"value": float(value), "unit": unit, "stderr": None, "ci95": None, "fixed": True,
            "note": "set by override, not measured"}


def override_material(rec: Mapping, **values) -> dict:
    """A copy of ``rec`` with material values replaced (keys of :data:`OVERRIDES`).

    ``E`` replaces the modulus, ``nu``/``rho`` the specimen's Poisson ratio and
    density; ``alpha``/``beta`` make the damping Rayleigh (an unset one kept
    from a Rayleigh record, else 0), ``tau`` Kelvin-Voigt. Overridden
    parameters are stored as fixed (no stderr). The copy is validated.
    """
    unknown = sorted(set(values) - set(OVERRIDES))
    if unknown:
        raise InputError(f"cannot override {unknown[0]!r} (known: {', '.join(OVERRIDES)})")
    if "tau" in values and ({"alpha", "beta"} & set(values)):
        raise InputError("override either Rayleigh alpha/beta or Kelvin-Voigt tau, not both")
    out = copy.deepcopy(dict(rec))
    material_from_record(out)                     # a usable material to start from
    params, mat = out["parameters"], out["specimen"]["material"]
    if "E" in values:
        params["E"] = _fixed(values["E"], OVERRIDES["E"])
    if "nu" in values:
        mat["poisson"] = float(values["nu"])
    if "rho" in values:
        mat["density_kg_m3"] = float(values["rho"])
    if {"alpha", "beta", "tau"} & set(values):
        old = out["model"]["damping"]
        new = "kelvin-voigt" if "tau" in values else "rayleigh"
        names = ("tau",) if new == "kelvin-voigt" else ("alpha", "beta")
        for n in [n for n in params if n in ("alpha", "beta", "tau") or n.startswith(("G_", "tau_"))]:
            if old != new or n not in names:
                del params[n]
        for n in names:
            if n in values:
                params[n] = _fixed(values[n], OVERRIDES[n])
            elif n not in params:
                params[n] = _fixed(0.0, OVERRIDES[n])
        out["model"]["damping"] = new
    material_from_record(out)                     # still valid and usable
    return out
