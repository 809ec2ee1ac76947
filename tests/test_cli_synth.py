"""``matcal synth``: outputs, truth, and one-line errors with nothing left behind."""
from __future__ import annotations

import json

import numpy as np
import pytest

from matcal.cli import main
from conftest import SPECIMENS

SAG = str(SPECIMENS / "moldstar30_sag.toml")
DECAY = str(SPECIMENS / "moldstar30_decay95.toml")
SMALL = ["--size", "320x180"]


def test_sag_png_with_effects(tmp_path, capsys):
    out = tmp_path / "sag.png"
    rc = main(["synth", "sag", SAG, "--E", "1e6", "--out", str(out), "--effect", "parallax=1.02",
               "--effect", "gravity_tilt=1.5deg", "--seed", "4", "--tilt-deg", "3", *SMALL])
    assert rc == 0
    assert "wrote" in capsys.readouterr().out
    d = json.loads((tmp_path / "sag.png.truth.json").read_text())
    assert {e["name"]: e["value"] for e in d["effects"]} == {"parallax": 1.02, "gravity_tilt": 1.5}
    assert d["scale"]["parallax_factor"] == pytest.approx(1.02)
    assert d["camera"]["tilt_x_deg"] == 3.0 and d["camera"]["image_size_px"] == [320, 180]
    tip = np.asarray(d["tip_mm"][0])
    assert tip[1] < -30.0 and 0 < tip[0] < 88.3              # a heavy-elastica droop


def test_strip_depth_option_is_parallax(tmp_path):
    out = tmp_path / "p.png"
    assert main(["synth", "sag", SAG, "--E", "1e6", "--out", str(out), "--strip-depth-mm", "8",
                 "--distance-mm", "400", *SMALL]) == 0
    d = json.loads((tmp_path / "p.png.truth.json").read_text())
    assert d["scale"]["strip_depth_mm"] == 8.0
    assert d["scale"]["parallax_factor"] == pytest.approx(400 / 392)
    assert main(["synth", "sag", SAG, "--E", "1e6", "--out", str(tmp_path / "q.png"),
                 "--strip-depth-mm", "8", "--effect", "parallax=1.01", *SMALL]) != 0


def test_sag_creep_video_from_the_solid(tmp_path):
    """Creep: each frame is the solid's sag at E/(1 + rate t) (checked at the last frame)."""
    from matcal.solid import StripModel, solve_static
    from matcal.specimen import load_specimen

    out = tmp_path / "c.mkv"
    assert main(["synth", "sag", SAG, "--E", "1e6", "--out", str(out), "--effect", "creep=0.05",
                 "--fps", "5", "--duration", "2", *SMALL]) == 0
    d = json.loads((tmp_path / "c.mkv.truth.json").read_text())
    tip = np.asarray(d["tip_mm"])
    assert len(tip) == 10 and np.all(np.diff(tip[:, 1]) < 0)
    st = solve_static(StripModel.from_specimen(load_specimen(SAG)), 1e6 / (1 + 0.05 * 1.8))
    assert np.allclose(tip[-1], st.tip_mm, atol=1e-3)
    assert main(["synth", "sag", SAG, "--E", "1e6", "--out", str(tmp_path / "c.png"),
                 "--effect", "creep=0.05", *SMALL]) != 0


def test_sag_initial_curvature_changes_the_shape(tmp_path):
    tips = {}
    for k in (0.0, 0.004):
        out = tmp_path / f"k{k}.png"
        assert main(["synth", "sag", SAG, "--E", "1e6", "--out", str(out),
                     "--effect", f"initial_curvature={k}", *SMALL]) == 0
        d = json.loads((tmp_path / f"k{k}.png.truth.json").read_text())
        tips[k] = np.asarray(d["tip_mm"][0])
        assert [e["name"] for e in d["effects"]] == ["initial_curvature"]
    # a stress-free curvature of +0.004/mm (curling up, against gravity) lifts the tip
    assert tips[0.004][1] > tips[0.0][1] + 1.0


def test_sag_clamp_rotation_turns_the_root(tmp_path):
    roots = {}
    for rot in (0.0, -5.0):
        out = tmp_path / f"r{rot}.png"
        assert main(["synth", "sag", SAG, "--E", "1e6", "--out", str(out),
                     "--effect", f"clamp_rotation={rot}", *SMALL]) == 0
        d = json.loads((tmp_path / f"r{rot}.png.truth.json").read_text())
        c = np.asarray(d["centerlines_mm"][0])
        roots[rot] = np.rad2deg(np.arctan2(c[1, 1] - c[0, 1], c[1, 0] - c[0, 0]))
    assert roots[-5.0] - roots[0.0] == pytest.approx(-5.0, abs=0.3)


def test_decay_short_video(tmp_path):
    out = tmp_path / "d.avi"
    rc = main(["synth", "decay", DECAY, "--E", "1e6", "--out", str(out), "--duration", "0.1",
               "--fps", "30", "--effect", "second_mode=0.1", "--zeta", "0.02", *SMALL])
    assert rc == 0
    d = json.loads((tmp_path / "d.avi.truth.json").read_text())
    assert d["frames"]["count"] == 3
    assert d["motion"]["zeta"] == [0.02, 0.02]
    assert d["motion"]["q0_mm"] == pytest.approx([11.5, 1.15])
    out = tmp_path / "r"
    assert main(["synth", "decay", DECAY, "--E", "1e6", "--out", str(out), "--duration", "0.05",
                 "--rolling-shutter-s", "0.01", "--flicker", "0.05", *SMALL]) == 0
    d = json.loads((tmp_path / "r.truth.json").read_text())
    assert d["rolling_shutter_s"] == 0.01 and d["render"]["flicker"] == 0.05
    assert 2.0 < d["motion"]["frequencies_hz"][0] < 2.8          # ~0.42 s period


@pytest.mark.parametrize("argv, msg", [
    (["synth", "sag", SAG, "--E", "1e6", "--effect", "wobble=1"], "unknown effect"),
    (["synth", "sag", SAG, "--E", "1e6", "--effect", "parallax=0.5"], "out of range"),
    (["synth", "sag", SAG, "--E", "1e6", "--effect", "gravity_tilt=2mm"], "unit"),
    (["synth", "sag", SAG, "--E", "-3"], "--E"),
    (["synth", "decay", SAG, "--E", "1e6"], "setup.test"),
    (["synth", "sag", SAG, "--E", "1e6", "--effect", "air_drag=0.1"], "decay"),
    (["synth", "sag", "nope.toml", "--E", "1e6"], "not found"),
    (["synth", "sag", SAG, "--E", "1e6", "--size", "big"], "--size"),
])
def test_bad_input_one_line_no_output(tmp_path, capsys, argv, msg):
    out = tmp_path / "x.png"
    rc = main([*argv, "--out", str(out), *SMALL[:0]])
    assert rc != 0
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and msg in err
    assert list(tmp_path.iterdir()) == []


def test_never_overwrites_without_force(tmp_path, capsys):
    out = tmp_path / "s.png"
    args = ["synth", "sag", SAG, "--E", "1e6", "--out", str(out), *SMALL]
    assert main(args) == 0
    before = out.read_bytes()
    assert main([*args, "--seed", "9"]) != 0
    assert "already exists" in capsys.readouterr().err
    assert out.read_bytes() == before
    assert main([*args, "--seed", "9", "--force"]) == 0
    assert out.read_bytes() != before
