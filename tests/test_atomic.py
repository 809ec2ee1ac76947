import os
import stat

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


# ---------------------------------------------------------------- output paths
@pytest.fixture
def places(tmp_path):
    (tmp_path / "afile").write_text("x")
    (tmp_path / "adir").mkdir()
    return tmp_path


@pytest.mark.parametrize("rel, kind, word", [
    ("afile", "dir", "exists and is not a directory"),
    ("afile/sub", "dir", "afile is a file, not a directory"),
    ("afile/x.json", "file", "afile is a file, not a directory"),
    ("adir", "file", "is a directory; give a file name"),
])
def test_check_output_path_refuses_one_line(places, rel, kind, word):
    from matcal.atomic import check_output_path
    with pytest.raises(InputError, match=word) as exc:
        check_output_path(places / rel, kind, "--out")
    assert "\n" not in str(exc.value) and str(exc.value).startswith("--out ")


@pytest.mark.parametrize("rel, kind", [("adir", "dir"), ("new/deeper", "dir"), ("adir/x.json", "file"),
                                       ("new/x.json", "file"), ("afile", "file")])
def test_check_output_path_accepts(places, rel, kind):
    from matcal.atomic import check_output_path
    assert check_output_path(places / rel, kind) == places / rel
    assert not (places / "new").exists()            # checks only, creates nothing


# ---------------------------------------------------------------- permissions
@pytest.fixture(params=[0o022, 0o027])
def umask(request):
    old = os.umask(request.param)
    yield request.param
    os.umask(old)


def test_outputs_follow_the_umask(tmp_path, umask):
    """Atomic files, staged records and synthetic media get 0o666 & ~umask, like a plain open()."""
    import numpy as np
    from matcal.atomic import umask_mode
    from matcal.synth.media import MediaWriter
    from matcal.synth.scene import RenderOptions

    assert umask_mode() == 0o666 & ~umask and umask_mode(directory=True) == 0o777 & ~umask
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    want = stat.S_IMODE(plain.stat().st_mode)
    atomic_write_text(tmp_path / "a.json", "{}")
    with OutputDir(tmp_path / "out") as od:
        atomic_write_text(od.path / "calibration.json", "{}")
        (od.path / "report.html").write_text("<html/>")
    got = {p.name: stat.S_IMODE(p.stat().st_mode)
           for p in [tmp_path / "a.json", *(tmp_path / "out").iterdir()]}
    frame = np.zeros((8, 8, 3), np.uint8)
    for name in ("sag.png", "frames"):
        w = MediaWriter(tmp_path / name, 1.0, RenderOptions(), (8, 8), 1)
        w.write(frame)
        w.commit(False)
        got[name] = stat.S_IMODE((tmp_path / name).stat().st_mode)
    assert got.pop("frames") == 0o777 & ~umask
    assert got == dict.fromkeys(["a.json", "calibration.json", "report.html", "sag.png"], want)


# ---------------------------------------------------------------- staged long runs
def _write(path, name, text="1"):
    (path / name).parent.mkdir(parents=True, exist_ok=True)
    (path / name).write_text(text)


def test_staged_run_moves_outputs_on_success(tmp_path):
    from matcal.atomic import StagedRun
    out = tmp_path / "fin"
    with StagedRun(out, ("tip.csv", "vtk"), force=False) as st:
        assert st.path == out / ".matcal-partial"
        _write(st.path, "tip.csv")
        _write(st.path, "vtk/fin_0000.vtu")
        _write(st.path, "vtk/fin_0001.vtu")
        assert not (out / "tip.csv").exists()           # nothing in place while running
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*")) == [
        "tip.csv", "vtk", "vtk/fin_0000.vtu", "vtk/fin_0001.vtu"]
    with pytest.raises(InputError, match="tip.csv already exists"):
        StagedRun(out, ("tip.csv", "vtk"), force=False).__enter__()
    with StagedRun(out, ("tip.csv", "vtk"), force=True) as st:     # a shorter re-run
        _write(st.path, "tip.csv", "2")
        _write(st.path, "vtk/fin_0000.vtu", "2")
    assert (out / "tip.csv").read_text() == "2"
    assert [p.name for p in (out / "vtk").iterdir()] == ["fin_0000.vtu"]    # no stale frame


def test_stopped_run_keeps_partial_and_does_not_block_a_rerun(tmp_path):
    from matcal.atomic import StagedRun
    out = tmp_path / "fin"
    for stop in (KeyboardInterrupt, RuntimeError):
        with pytest.raises(stop):
            with StagedRun(out, ("tip.csv",)) as st:
                _write(st.path, "tip.csv", "t_s\n0.1\n")
                raise stop()
        assert (out / ".matcal-partial" / "tip.csv").read_text() == "t_s\n0.1\n"
        assert not (out / "tip.csv").exists()
    with StagedRun(out, ("tip.csv",)) as st:
        assert [p.name for p in st.path.iterdir()] == [".matcal-run"]   # the old partial is gone
        _write(st.path, "tip.csv")
    assert sorted(p.name for p in out.iterdir()) == ["tip.csv"]


def test_stop_before_any_output_leaves_nothing(tmp_path):
    from matcal.atomic import StagedRun
    with pytest.raises(InputError):
        with StagedRun(tmp_path / "new", ("tip.csv",)):
            raise InputError("bad resolution")
    assert not (tmp_path / "new").exists()


def test_staged_run_never_removes_a_foreign_folder(tmp_path):
    from matcal.atomic import StagedRun
    _write(tmp_path / "fin" / ".matcal-partial", "mine.txt")
    with pytest.raises(InputError, match="not made by matcal"):
        StagedRun(tmp_path / "fin", ("tip.csv",)).__enter__()
    assert (tmp_path / "fin" / ".matcal-partial" / "mine.txt").is_file()
