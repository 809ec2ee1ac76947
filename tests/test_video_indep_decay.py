"""Tip traces of decay videos from the independent generator (tests/indep, not matcal.synth).

Translucent Ecoflex and opaque strips hanging from the three clamp looks,
1280x720 and 1920x1080, mp4v and MJPG, motion blur of the generator's
shutter (1/250 or 1/120 s): at least 95 % of the frames tracked and the tip
within 0.1 mm rms of the generator's truth (its ``tip_mm``, lab frame,
gravity-aligned; the lab origin is matcal's own clamp edge, so an origin
error shows up here). Short clips (0.5 s at 60 fps, about one period); the
1920x1080 cases are slow. The cases short of the target are listed with
their measured figures (strict xfail); docs/measurement.md has the table.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from indep import as_specimen, available_codecs, random_look, random_specimen, render_decay
from matcal.video.track import track_tip

E_OF = {"Ecoflex 30": 72e3, "Mold Star 30": 6.0e5}


def _decay(tmp_path, seed, size, codec, clamp, strip, duration_s=0.5):
    if codec not in available_codecs():
        pytest.skip(f"this OpenCV cannot write {codec}")
    rng = np.random.default_rng(seed)
    look = replace(random_look(rng, video=True, strip=strip, clamp=clamp, size=size), codec=codec)
    material = "Ecoflex 30" if strip == "white_translucent" else "Mold Star 30"
    d = random_specimen(rng, "decay", material, E_OF[material])
    spec = as_specimen(d)
    truth = render_decay(spec, E_OF[material], look, tmp_path / "decay", seed=seed,
                         release_mm=0.08 * spec.geometry.free_length_mm, duration_s=duration_s)
    return spec, truth


def _score(df, truth):
    tip = np.asarray(truth["tip_mm"])
    ok = df["lost"].to_numpy() == 0
    err = np.hypot(df.x_mm.to_numpy() - tip[:, 0], df.y_mm.to_numpy() - tip[:, 1])[ok]
    return float(ok.mean()), float(np.sqrt(np.mean(err ** 2)))


def _not_yet(reason):
    """A case short of the target today (measured figures in the reason); strict,
    so a tracker that meets it must move it to the passing cases."""
    return [pytest.mark.slow, pytest.mark.xfail(strict=True, reason=reason)]


CASES = [
    (7, (1280, 720), "mp4v", "aluminium", "blue"),
    (8, (1280, 720), "MJPG", "printed_white", "red"),
    pytest.param(10, (1920, 1080), "MJPG", "anodised", "blue", marks=pytest.mark.slow),
    pytest.param(9, (1280, 720), "mp4v", "aluminium", "black", marks=_not_yet(
        "all frames tracked, tip y bias +0.13 mm (the aluminium face found ~1 px low): "
        "rms 0.131 mm")),
    pytest.param(1, (1280, 720), "MJPG", "printed_white", "white_translucent", marks=_not_yet(
        "all frames tracked, x +-0.02 mm, y bias +0.18 mm (white face 0.7 px low plus "
        "the end rim's inset): rms 0.184 mm")),
    pytest.param(2, (1280, 720), "mp4v", "anodised", "white_translucent", marks=_not_yet(
        "12 px wide strip, first frame on its lightened band, tracked on the grid lines' "
        "attenuation: all frames tracked, x +0.18 +- 0.17 mm (origin 0.95 px off along "
        "the face), rms 0.26 mm")),
    pytest.param(4, (1280, 720), "MJPG", "aluminium", "white_translucent", marks=_not_yet(
        "first frame: 'strip tip not found'")),
    pytest.param(3, (1920, 1080), "mp4v", "anodised", "white_translucent", marks=_not_yet(
        "first frame: 'strip tip not found'")),
    pytest.param(5, (1920, 1080), "MJPG", "printed_white", "white_translucent",
                 marks=_not_yet(
                     "first frame on its rims with the major lines masked (tip within "
                     "0.3 px): 83 % of frames tracked, x +0.04 +- 0.05 mm, y +0.31 +- "
                     "0.16 mm (clamp face found 1.7 px low): rms 0.35 mm")),
    pytest.param(6, (1920, 1080), "mp4v", "aluminium", "white_translucent",
                 marks=_not_yet("first frame: 'strip tip not found' (the strip hangs along a "
                                "major line below a crossing one)")),
]


@pytest.mark.parametrize("seed, size, codec, clamp, strip", CASES)
def test_decay_tip_tracked_against_the_generator(tmp_path, seed, size, codec, clamp, strip):
    spec, truth = _decay(tmp_path, seed, size, codec, clamp, strip)
    df = track_tip(truth["media"], spec=spec)
    tracked, rms = _score(df, truth)
    assert df.attrs["look"] == ("opaque" if strip != "white_translucent" else "translucent")
    assert tracked >= 0.95 and rms <= 0.1, (tracked, rms)
