"""matcal.video on scenes of the independent generator (tests/indep, not matcal.synth).

Sag photos at 1280x720 whose root leaves the clamp rotated (the
``clamp_rotation`` effect), exactly at the clamp block's split line. The
truth is the generator's: ``clamp_edge_px`` (the lab origin) and the
mid-line in the lab frame. Measured with the cases below (seeds 100 + i of
``docs/measurement.md``'s table): origin within 0.40 px, mid-line RMS within
0.048 mm, tip within 0.056 mm on the anodised block.
"""
from __future__ import annotations

import numpy as np
import pytest

from indep import as_specimen, random_look, random_specimen, render_sag
from matcal.video.grid import calibrate_grid
from matcal.video.strip import measure_strip


def _sag(clamp, strip, rot, seed):
    rng = np.random.default_rng(seed)
    look = random_look(rng, clamp=clamp, strip=strip, size=(1280, 720))
    d = random_specimen(rng, "sag", "Mold Star 30", 1.0e6)
    img, truth = render_sag(d, 1.0e6, look, effect=("clamp_rotation", rot), seed=seed - 100)
    spec = as_specimen(d)
    return spec, truth, measure_strip(img, calibrate_grid(img), spec)


def _errors(truth, m):
    from scipy.spatial import cKDTree
    cl = np.asarray(truth["centerline_mm"])
    rms = float(np.sqrt(np.mean(cKDTree(cl).query(m.centerline_mm)[0] ** 2)))
    return (float(np.hypot(*(m.origin_px - np.asarray(truth["clamp_edge_px"])))), rms,
            float(np.hypot(*(m.tip_mm - np.asarray(truth["tip_mm"])))))


@pytest.mark.parametrize("strip, rot, seed", [
    ("black", -8.0, 100),
    pytest.param("black", -3.0, 101, marks=pytest.mark.slow),
    pytest.param("blue", -8.0, 102, marks=pytest.mark.slow),
    pytest.param("blue", -3.0, 103, marks=pytest.mark.slow)])
def test_rotated_root_at_the_split_line_of_an_anodised_block(strip, rot, seed):
    spec, truth, m = _sag("anodised", strip, rot, seed)
    origin_px, rms_mm, tip_mm = _errors(truth, m)
    assert m.look == "opaque"
    assert origin_px < 0.5 and rms_mm < 0.06 and tip_mm < 0.07
