"""Specimen and test-setup description: dataclasses, TOML loading, validation.

The specimen file format is fixed by the project contract (see
``docs/specimen.md``). Units are in the key names (``_mm``, ``_kg_m3``);
inside the dataclasses lengths stay in mm as written, with SI helpers
(``*_m`` properties) for the mechanics.

Example
-------
>>> from matcal.specimen import Specimen
>>> s = Specimen.from_dict({
...     "name": "demo",
...     "material": {"name": "Mold Star 30", "density_kg_m3": 1120.0, "poisson": 0.49},
...     "geometry": {"length_mm": 105.0, "width_mm": 38.0, "thickness_mm": 2.1,
...                  "clamp_mm": 16.7},
...     "setup": {"test": "sag", "grid_pitch_mm": 1.0, "clamp_side": "left"}})
>>> round(s.geometry.free_length_mm, 1), s.plane
(88.3, 'strain')
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

from .errors import InputError

__all__ = ["Material", "Geometry", "Setup", "Specimen", "load_specimen", "PLANE_STRAIN_RATIO"]

#: width/thickness at or above which a strip is modelled in plane strain.
PLANE_STRAIN_RATIO = 5.0

_TESTS = ("sag", "decay")
_CLAMP_SIDES = {"sag": ("left", "right"), "decay": ("top",)}


@dataclass(frozen=True)
class Material:
    """Material constants given by the user (E is what matcal measures)."""

    name: str
    density_kg_m3: float
    poisson: float

    def validate(self) -> None:
        if not self.density_kg_m3 > 0:
            raise InputError(f"material.density_kg_m3 must be > 0, got {self.density_kg_m3}")
        if not (-1.0 < self.poisson < 0.5):
            raise InputError(f"material.poisson must be in (-1, 0.5), got {self.poisson}")


@dataclass(frozen=True)
class Geometry:
    """Strip dimensions in mm. ``length_mm`` includes the clamped part."""

    length_mm: float
    width_mm: float
    thickness_mm: float
    clamp_mm: float
    thickness_tol_mm: float = 0.0

    @property
    def free_length_mm(self) -> float:
        """Length outside the clamp, mm."""
        return self.length_mm - self.clamp_mm

    @property
    def free_length_m(self) -> float:
        return self.free_length_mm * 1e-3

    @property
    def thickness_m(self) -> float:
        return self.thickness_mm * 1e-3

    @property
    def width_m(self) -> float:
        return self.width_mm * 1e-3

    def validate(self) -> None:
        for key in ("length_mm", "width_mm", "thickness_mm"):
            v = getattr(self, key)
            if not v > 0:
                raise InputError(f"geometry.{key} must be > 0, got {v}")
        if not self.clamp_mm >= 0:
            raise InputError(f"geometry.clamp_mm must be >= 0, got {self.clamp_mm}")
        if not self.clamp_mm < self.length_mm:
            raise InputError(
                f"geometry.clamp_mm ({self.clamp_mm}) must be smaller than "
                f"geometry.length_mm ({self.length_mm})")
        if not self.thickness_tol_mm >= 0:
            raise InputError(
                f"geometry.thickness_tol_mm must be >= 0, got {self.thickness_tol_mm}")
        if self.thickness_tol_mm >= self.thickness_mm:
            raise InputError(
                f"geometry.thickness_tol_mm ({self.thickness_tol_mm}) must be smaller than "
                f"geometry.thickness_mm ({self.thickness_mm})")


@dataclass(frozen=True)
class Setup:
    """How the test was filmed."""

    test: str
    grid_pitch_mm: float = 1.0
    clamp_side: str = "left"

    def validate(self) -> None:
        if self.test not in _TESTS:
            raise InputError(f"setup.test must be one of {list(_TESTS)}, got {self.test!r}")
        if not self.grid_pitch_mm > 0:
            raise InputError(f"setup.grid_pitch_mm must be > 0, got {self.grid_pitch_mm}")
        allowed = _CLAMP_SIDES[self.test]
        if self.clamp_side not in allowed:
            raise InputError(
                f"setup.clamp_side must be one of {list(allowed)} for a {self.test} test, "
                f"got {self.clamp_side!r}")


@dataclass(frozen=True)
class Specimen:
    """A strip, its material, and how it was tested."""

    name: str
    material: Material
    geometry: Geometry
    setup: Setup
    source: str | None = None  # path it was read from, if any

    # ------------------------------------------------------------ derived
    @property
    def plane(self) -> str:
        """``"strain"`` for wide strips (width/thickness >= 5), else ``"stress"``."""
        g = self.geometry
        return "strain" if g.width_mm / g.thickness_mm >= PLANE_STRAIN_RATIO else "stress"

    @property
    def effective_modulus_factor(self) -> float:
        """E'/E: 1/(1-nu^2) in plane strain, 1 in plane stress."""
        nu = self.material.poisson
        return 1.0 / (1.0 - nu * nu) if self.plane == "strain" else 1.0

    def bending_stiffness_per_width(self, E: float) -> float:
        """Bending stiffness per unit width, N*m (E in Pa)."""
        h = self.geometry.thickness_m
        return E * self.effective_modulus_factor * h ** 3 / 12.0

    def weight_per_area(self, g: float = 9.81) -> float:
        """Self-weight per unit width per unit length, N/m^2."""
        return self.material.density_kg_m3 * g * self.geometry.thickness_m

    def heavy_elastica_number(self, E: float, g: float = 9.81) -> float:
        """kappa = w L^3 / EI of the free length (dimensionless)."""
        L = self.geometry.free_length_m
        return self.weight_per_area(g) * L ** 3 / self.bending_stiffness_per_width(E)

    def replace(self, **sections: Any) -> "Specimen":
        """Copy with fields changed; nested sections may be given as dicts.

        ``s.replace(geometry={"clamp_mm": 10.0})`` changes one key.
        """
        kw: dict[str, Any] = {}
        for k, v in sections.items():
            cur = getattr(self, k)
            if isinstance(v, Mapping) and dataclasses.is_dataclass(cur):
                v = dataclasses.replace(cur, **v)
            kw[k] = v
        out = dataclasses.replace(self, **kw)
        out.validate()
        return out

    def validate(self) -> None:
        self.material.validate()
        self.geometry.validate()
        self.setup.validate()

    # ------------------------------------------------------------ (de)serialise
    def to_dict(self) -> dict[str, Any]:
        """The specimen as parsed (the calibration record's ``specimen`` block)."""
        d = {
            "name": self.name,
            "material": dataclasses.asdict(self.material),
            "geometry": dataclasses.asdict(self.geometry),
            "setup": dataclasses.asdict(self.setup),
        }
        return d

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str | None = None) -> "Specimen":
        """Build and validate from a parsed TOML/JSON mapping.

        Raises
        ------
        InputError
            Unknown key, missing required key, wrong type, impossible value.
        """
        if not isinstance(data, Mapping):
            raise InputError("specimen must be a table of keys")
        _check_keys(data, {"name", "material", "geometry", "setup"}, {"name"}, "")
        sections = {}
        for sec, klass in (("material", Material), ("geometry", Geometry), ("setup", Setup)):
            sections[sec] = _build(klass, data.get(sec), sec)
        name = data.get("name", "")
        if not isinstance(name, str):
            raise InputError(f"name must be a string, got {name!r}")
        spec = cls(name=name, source=source, **sections)
        spec.validate()
        return spec


def read_toml(path: Path, what: str) -> dict:
    """The parsed TOML file ``path``; ``what`` names it in the one-line errors.

    Raises
    ------
    InputError
        Missing or unreadable file, or a TOML syntax error (the message names the file).
    """
    if not path.is_file():
        raise InputError(f"{what} not found: {path}")
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML ({exc})") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror})") from None


def load_specimen(path: str | Path) -> Specimen:
    """Read and validate a specimen TOML file.

    Raises
    ------
    InputError
        Missing or unreadable file, TOML syntax error, or any invalid key/value;
        the message names the file and the key.
    """
    p = Path(path)
    data = read_toml(p, "specimen file")
    try:
        return Specimen.from_dict(data, source=str(p))
    except InputError as exc:
        raise InputError(f"{p}: {exc}") from None


# ---------------------------------------------------------------- helpers
def _check_keys(data: Mapping[str, Any], allowed: set[str], optional: set[str], prefix: str):
    for k in data:
        if k not in allowed:
            raise InputError(f"unknown key '{prefix}{k}'")
    for k in sorted(allowed - optional):
        if k not in data:
            raise InputError(f"missing required key '{prefix}{k}'")


def _build(klass, table, sec: str):
    if table is None:
        raise InputError(f"missing required section [{sec}]")
    if not isinstance(table, Mapping):
        raise InputError(f"'{sec}' must be a table ([{sec}])")
    fields = {f.name: f for f in dataclasses.fields(klass)}
    optional = {n for n, f in fields.items()
                if f.default is not dataclasses.MISSING}
    _check_keys(table, set(fields), optional, sec + ".")
    kw = {}
    for k, v in table.items():
        ftype = fields[k].type
        if ftype in ("float", float):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise InputError(f"{sec}.{k} must be a number, got {v!r}")
            v = float(v)
        elif ftype in ("str", str):
            if not isinstance(v, str):
                raise InputError(f"{sec}.{k} must be a string, got {v!r}")
        kw[k] = v
    return klass(**kw)
