import pytest

from matcal.errors import InputError
from matcal.specimen import load_specimen

from conftest import SPECIMENS, make_specimen


#: bundled strip specimens (bell.toml is a bell file, checked by tests/test_fsi_bellspec.py)
STRIPS = sorted(p for p in SPECIMENS.glob("*.toml") if p.name != "bell.toml")


def test_strip_specimens_are_bundled():
    assert len(STRIPS) >= 5


@pytest.mark.parametrize("path", STRIPS, ids=lambda p: p.name)
def test_bundled_specimens_load(path):
    s = load_specimen(path)
    assert s.geometry.free_length_mm > 0
    assert s.plane in ("strain", "stress")


def test_plane_choice_and_stiffness():
    wide = make_specimen()
    assert wide.plane == "strain"
    assert wide.effective_modulus_factor == pytest.approx(1 / (1 - 0.49 ** 2))
    narrow = make_specimen(geometry={"width_mm": 8.0})
    assert narrow.plane == "stress"
    # EI per width = E h^3 / 12 (plane stress)
    assert narrow.bending_stiffness_per_width(1e6) == pytest.approx(1e6 * 2.1e-3 ** 3 / 12)


def test_heavy_elastica_number_of_thesis_strip():
    s = make_specimen()
    k = s.heavy_elastica_number(1e6)
    assert 15 < k < 40  # facts.md: w L^3 / EI ~ 15-40 for the thesis strips


@pytest.mark.parametrize("sec,key,value,needle", [
    ("geometry", "thickness_mm", 0.0, "geometry.thickness_mm"),
    ("geometry", "thickness_mm", -1.0, "geometry.thickness_mm"),
    ("geometry", "clamp_mm", 105.0, "geometry.clamp_mm"),
    ("material", "poisson", 0.5, "material.poisson"),
    ("material", "density_kg_m3", 0.0, "material.density_kg_m3"),
    ("setup", "test", "bend", "setup.test"),
    ("setup", "clamp_side", "top", "setup.clamp_side"),
    ("geometry", "width_mm", "wide", "geometry.width_mm"),
])
def test_bad_values_name_the_key(sec, key, value, needle):
    with pytest.raises(InputError, match=needle.replace(".", r"\.")):
        make_specimen(**{sec: {key: value}})


def test_unknown_and_missing_keys(tmp_path):
    text = (SPECIMENS / "moldstar30_sag.toml").read_text()
    p = tmp_path / "s.toml"
    p.write_text(text.replace("poisson = 0.49", "poisson = 0.49\ncolour = 'blue'"))
    with pytest.raises(InputError, match="unknown key 'material.colour'"):
        load_specimen(p)
    p.write_text(text.replace("density_kg_m3 = 1120.0\n", ""))
    with pytest.raises(InputError, match="missing required key 'material.density_kg_m3'"):
        load_specimen(p)
    p.write_text("name = [")
    with pytest.raises(InputError, match="not valid TOML"):
        load_specimen(p)
    with pytest.raises(InputError, match="not found"):
        load_specimen(tmp_path / "nope.toml")


def test_specimen_doc_lists_every_key_and_the_module_points_to_it():
    """docs/specimen.md (named in matcal.specimen's docstring) has one table row per key."""
    import dataclasses
    import re

    import matcal.specimen as ms
    from conftest import REPO
    doc = REPO / "docs" / "specimen.md"
    assert "docs/specimen.md" in ms.__doc__ and doc.is_file()
    rows = set(re.findall(r"^\| `([a-z0-9_.]+)` \|", doc.read_text(), flags=re.M))
    keys = {"name"} | {f"{sec}.{f.name}" for sec, cls in (("material", ms.Material),
                                                          ("geometry", ms.Geometry),
                                                          ("setup", ms.Setup))
                       for f in dataclasses.fields(cls)}
    assert rows == keys
