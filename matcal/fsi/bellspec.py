"""The bell specimen file (TOML): fins, membranes, and the homogenised solids they give.

Format (``data/specimens/bell.toml``; every key required unless marked)::

    name = "bell-six-fin"              # optional, free text
    [fins]
    count = 6                          # number of fin-like sections
    thickness_mm = 3.0                 # fin thickness = shell thickness of the bell mesh
    width_r_mm = [15.0, 105.0]         # mid-surface radii of the width table, increasing
    width_mm = [25.0, 40.0]            # circumferential width of one fin there (linear in r)
    [membrane]
    thickness_mm = 0.5
    record = "calibration.json"        # calibration record of the membrane rubber,
                                       # relative to the file
    [model]                            # optional section
    matrix_poisson = 0.0               # Poisson ratio of the smeared matrix, [0, 0.5)
    wrinkled_fraction = 0.001          # stiffness share a wrinkled membrane keeps, (0, 1]
    hoop_smoothing_strain = 0.002      # smoothing strain of the tension-only hoop, > 0
    [hull]                             # optional section (free swimming, ``--swim``)
    mass_g = 100.0                     # rigid mass moving with the apex (syringe, servo, housing), >= 0
    volume_cm3 = 80.0                  # its displaced volume, >= 0; absent: the swimmer
                                       # (bell + hull) is neutrally buoyant

The fin materials are the bell regions' own records (Mold Star 30 centre,
Ecoflex 30 margin); :func:`homogenised_solids` turns each region's isotropic
:class:`~matcal.fsi.coupling.SolidProperties` into the law of
:func:`matcal.solid.bellmaterial.homogenised_bell_law` and the region's
effective density (below). Unknown or missing keys and impossible values are
one-line :class:`~matcal.errors.InputError` naming the file and the key.

Effective density: the model's shell occupies the full thickness ``h``
everywhere, while the real bell has fins (fraction ``phi``), the membrane
(``t_m`` of the gap) and water in the rest of the gaps. Smearing all three,
``rho_eff = phi rho_f + (1 - phi) (t_m/h rho_m + (1 - t_m/h) rho_w)``, keeps
the net weight ``g (rho_eff - rho_w)`` of the real bell exactly and counts the
gap water as moving with the bell; each region takes the mean over its
mid-surface (weight r ds).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..errors import InputError
from ..specimen import read_toml

__all__ = ["BellSpecimen", "load_bell_specimen", "default_bell_specimen", "homogenised_solids",
           "effective_density"]

_KEYS = {"": ({"name", "fins", "membrane", "model", "hull"}, {"name", "model", "hull"}),
         "hull": ({"mass_g", "volume_cm3"}, {"mass_g", "volume_cm3"}),
         "fins": ({"count", "thickness_mm", "width_r_mm", "width_mm"}, set()),
         "membrane": ({"thickness_mm", "record"}, set()),
         "model": ({"matrix_poisson", "wrinkled_fraction", "hoop_smoothing_strain"},
                   {"matrix_poisson", "wrinkled_fraction", "hoop_smoothing_strain"})}


@dataclass(frozen=True)
class BellSpecimen:
    """A parsed, validated bell file (lengths in mm as written).

    Attributes
    ----------
    name : str
    fins : int
    thickness_mm : float
    width_r_mm, width_mm : tuple of float
    membrane_thickness_mm : float
    membrane_record : Path          absolute path of the membrane's calibration record
    hull_mass_g : float             rigid mass moving with the apex (free swimming)
    hull_volume_cm3 : float or None its displaced volume (None: the swimmer is neutrally buoyant)
    matrix_poisson : float
    wrinkled_fraction : float
    hoop_smoothing_strain : float
    source : str or None            the file it was read from
    """

    name: str
    fins: int
    thickness_mm: float
    width_r_mm: tuple
    width_mm: tuple
    membrane_thickness_mm: float
    membrane_record: Path
    matrix_poisson: float = 0.0
    wrinkled_fraction: float = 1e-3
    hoop_smoothing_strain: float = 2e-3
    source: str | None = None
    hull_mass_g: float = 0.0
    hull_volume_cm3: float | None = None

    def fill_fraction(self, r_m):
        """Fin fraction of the circumference at mid-surface radii ``r_m`` (m)."""
        from ..solid.bellmaterial import fill_fraction

        return fill_fraction(r_m, self.fins, 1e-3 * np.asarray(self.width_r_mm), 1e-3 * np.asarray(self.width_mm))


def _check_keys(table: Mapping, sec: str):
    allowed, optional = _KEYS[sec]
    where = f"{sec}." if sec else ""
    for k in table:
        if k not in allowed:
            raise InputError(f"unknown key '{where}{k}'")
    for k in sorted(allowed - optional):
        if k not in table:
            raise InputError(f"missing required key '{where}{k}'")


def _number(table, sec, key, lo=None, hi=None, integer=False, lo_open=True):
    v = table[key]
    ok = isinstance(v, int) if integer else isinstance(v, (int, float))
    if isinstance(v, bool) or not ok or not np.isfinite(v):
        raise InputError(f"{sec}.{key} must be {'an integer' if integer else 'a number'}, got {v!r}")
    if lo is not None and not (v > lo if lo_open else v >= lo):
        raise InputError(f"{sec}.{key} must be {'>' if lo_open else '>='} {lo}, got {v}")
    if hi is not None and not v < hi:
        raise InputError(f"{sec}.{key} must be < {hi}, got {v}")
    return v


def _table(data, sec):
    t = data.get(sec, {})
    if not isinstance(t, Mapping):
        raise InputError(f"'{sec}' must be a table ([{sec}])")
    _check_keys(t, sec)
    return t


def _widths(fins: Mapping):
    rs, ws = fins["width_r_mm"], fins["width_mm"]
    for key, arr in (("width_r_mm", rs), ("width_mm", ws)):
        if (not isinstance(arr, list) or not arr
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in arr)):
            raise InputError(f"fins.{key} must be a non-empty list of numbers")
    if len(rs) != len(ws):
        raise InputError(f"fins.width_r_mm and fins.width_mm must have the same length ({len(rs)} vs {len(ws)})")
    if not (all(np.isfinite(rs)) and rs[0] >= 0 and all(b > a for a, b in zip(rs, rs[1:]))):
        raise InputError("fins.width_r_mm must be >= 0 and strictly increasing")
    if not all(np.isfinite(w) and w > 0 for w in ws):
        raise InputError("fins.width_mm must be > 0")
    return tuple(float(x) for x in rs), tuple(float(x) for x in ws)


def bell_from_dict(data: Mapping[str, Any], base_dir: Path = Path("."), source: str | None = None) -> BellSpecimen:
    """Build and validate a :class:`BellSpecimen` from a parsed mapping (record paths relative to ``base_dir``)."""
    if not isinstance(data, Mapping):
        raise InputError("bell file must be a table of keys")
    _check_keys(data, "")
    name = data.get("name", "")
    if not isinstance(name, str):
        raise InputError(f"name must be a string, got {name!r}")
    fins, mem, model = _table(data, "fins"), _table(data, "membrane"), _table(data, "model")
    count = _number(fins, "fins", "count", lo=1, integer=True, lo_open=False)
    h = float(_number(fins, "fins", "thickness_mm", lo=0))
    rs, ws = _widths(fins)
    tm = float(_number(mem, "membrane", "thickness_mm", lo=0))
    if not tm <= h:
        raise InputError(f"membrane.thickness_mm ({tm}) must not exceed fins.thickness_mm ({h})")
    rec = mem["record"]
    if not isinstance(rec, str) or not rec:
        raise InputError(f"membrane.record must be a path, got {rec!r}")
    rec_path = (Path(base_dir) / rec).resolve()
    if not rec_path.is_file():
        raise InputError(f"membrane.record: file not found: {rec_path}")
    nu0 = float(_number(model, "model", "matrix_poisson", lo=0.0, hi=0.5, lo_open=False)) \
        if "matrix_poisson" in model else 0.0
    fw = float(_number(model, "model", "wrinkled_fraction", lo=0.0, hi=1.0 + 1e-12)) \
        if "wrinkled_fraction" in model else 1e-3
    e0 = float(_number(model, "model", "hoop_smoothing_strain", lo=0.0, hi=0.1)) \
        if "hoop_smoothing_strain" in model else 2e-3
    hull = _table(data, "hull")
    hm = float(_number(hull, "hull", "mass_g", lo=0.0, lo_open=False)) if "mass_g" in hull else 0.0
    hv = float(_number(hull, "hull", "volume_cm3", lo=0.0, lo_open=False)) if "volume_cm3" in hull else None
    return replace(BellSpecimen(name, int(count), h, rs, ws, tm, rec_path, nu0, fw, e0, source),
                   hull_mass_g=hm, hull_volume_cm3=hv)


def load_bell_specimen(path) -> BellSpecimen:
    """Read and validate a bell TOML file.

    Raises
    ------
    InputError
        Missing or unreadable file, TOML syntax error, or an invalid key/value;
        the message names the file and the key.
    """
    p = Path(path)
    data = read_toml(p, "bell file")
    try:
        return bell_from_dict(data, p.parent, str(p))
    except InputError as exc:
        raise InputError(f"{p}: {exc}") from None


def default_bell_specimen() -> BellSpecimen:
    """The bundled ``data/specimens/bell.toml`` (through :mod:`matcal.bundled`)."""
    from ..bundled import data_dir

    return load_bell_specimen(data_dir() / "specimens" / "bell.toml")


def effective_density(spec: BellSpecimen, rho_fin: float, rho_membrane: float, rho_water: float,
                      r0: float, r1: float, geometry) -> float:
    """Mean smeared density (kg/m^3) of the shell between mid-surface radii r0 and r1 (m), weight r ds."""
    r = np.linspace(r0, r1, 401)
    slope = 2.0 * geometry.height * r / geometry.radius ** 2
    wt = r * np.sqrt(1.0 + slope ** 2)
    phi = spec.fill_fraction(r)
    f = spec.membrane_thickness_mm / spec.thickness_mm
    rho = phi * rho_fin + (1.0 - phi) * (f * rho_membrane + (1.0 - f) * rho_water)
    return float(np.sum(rho * wt) / np.sum(wt)) if np.sum(wt) > 0 else float(rho[0])


def homogenised_solids(spec: BellSpecimen, solids: dict, geometry, rho_water: float) -> dict:
    """The bell regions' solids with the homogenised law and density.

    Parameters
    ----------
    spec : BellSpecimen
    solids : dict ``{"centre": SolidProperties, "margin": SolidProperties}``
        Isotropic fin materials of the regions (E, nu, rho, damping from their records).
    geometry : matcal.fsi.meshing.BellGeometry
        Its thickness must be the file's fin thickness.
    rho_water : float, kg/m^3

    Returns
    -------
    dict of the same keys: SolidProperties with ``law`` = the region's
    :class:`~matcal.solid.bellmaterial.FibreShell` (per unit E of its fin
    material), ``rho`` = the effective density; E, nu and damping unchanged.
    """
    from ..record import load_record, material_from_record
    from ..solid.bellmaterial import homogenised_bell_law

    if not np.isclose(1e3 * geometry.thickness, spec.thickness_mm, rtol=1e-9):
        raise InputError(f"bell file: fins.thickness_mm = {spec.thickness_mm} differs from the bell mesh's "
                         f"shell thickness {1e3 * geometry.thickness:g} mm")
    mem = material_from_record(load_record(spec.membrane_record))
    spans = {"centre": (0.0, geometry.centre_radius), "margin": (geometry.centre_radius, geometry.radius)}
    out = {}
    for name, s in solids.items():
        law = homogenised_bell_law(
            fins=spec.fins, width_r=1e-3 * np.asarray(spec.width_r_mm), width=1e-3 * np.asarray(spec.width_mm),
            thickness=1e-3 * spec.thickness_mm, membrane_thickness=1e-3 * spec.membrane_thickness_mm,
            E_fin=s.E, nu_fin=s.nu, E_membrane=mem.E, radius=geometry.radius, height=geometry.height,
            nu_matrix=spec.matrix_poisson, wrinkled_fraction=spec.wrinkled_fraction,
            e0=spec.hoop_smoothing_strain)
        rho = effective_density(spec, s.rho, mem.rho, rho_water, *spans.get(name, (0.0, geometry.radius)),
                                geometry)
        out[name] = replace(s, law=law, rho=rho)
    return out
