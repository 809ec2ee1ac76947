import pytest

from matcal.atomic import OutputDir, atomic_write_text
from matcal.errors import InputError


def test_atomic_write_refuses_overwrite(tmp_path):
    p = tmp_path / "a.json"
    atomic_write_text(p, "1")
    with pytest.raises(InputError, match="already exists"):
        atomic_write_text(p, "2")
    assert p.read_text() == "1"
    atomic_write_text(p, "3", force=True)
    assert p.read_text() == "3"
    assert [x.name for x in tmp_path.iterdir()] == ["a.json"]


def test_output_dir_leaves_nothing_on_error(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(RuntimeError):
        with OutputDir(out) as od:
            (od.path / "calibration.json").write_text("{}")
            raise RuntimeError("fit failed")
    assert list(out.iterdir()) == []
    with OutputDir(out) as od:
        (od.path / "calibration.json").write_text("{}")
    assert [x.name for x in out.iterdir()] == ["calibration.json"]
