"""Clamp face and strip root on drawn scenes: clamp looks x root rotations x strip looks.

The scenes are drawn by tests/_drawn.py (not matcal.synth): a top clamp of
three looks (black anodised with screws, bare aluminium with a shadowed
chamfer, white 3D print casting a soft shadow), each with its dark split
line ending exactly where the strip leaves; the strip's root rotated by up
to +-10 degrees. Measured (5 px/mm, seeds as below): origin within 0.22 px
(opaque) / 0.35 px (translucent) of the truth, tip within 0.18 / 0.25 px.
"""
from __future__ import annotations

import numpy as np
import pytest

from matcal.video.cover import paper_view
from matcal.video.grid import calibrate_grid
from matcal.video.strip import measure_strip
from _drawn import LOOKS, draw_decay_frame
from conftest import make_specimen

STRIPS = {"black": dict(strip_bgr=(30.0, 30.0, 30.0)),
          "blue": dict(strip_bgr=(150.0, 60.0, 30.0)),
          "translucent": dict(strip_bgr=(245.0, 245.0, 245.0), strip_alpha=0.55, rim=0.3)}
SPEC = make_specimen("decay", geometry={"length_mm": 60.0, "clamp_mm": 10.0})


def _measure(look, strip, root_deg, **kw):
    d = draw_decay_frame(look, root_deg=root_deg, size=(480, 360), seed=int(root_deg) + 20,
                         **STRIPS[strip], **kw)
    cam = calibrate_grid(d.image)
    return d, cam, measure_strip(d.image, cam, SPEC)


@pytest.mark.parametrize("look, root_deg", [("dark", -10.0), ("alu", 6.0), ("white", 10.0)])
@pytest.mark.parametrize("strip", ["black", "translucent"])
def test_root_at_the_split_line(look, strip, root_deg):
    d, cam, m = _measure(look, strip, root_deg)
    assert m.look == ("translucent" if strip == "translucent" else "opaque")
    tol = 0.5 if strip == "translucent" else 0.3                     # px
    assert np.hypot(*(m.origin_px - d.origin_px)) < tol
    assert np.hypot(*(m.tip_px - d.tip_px)) < 1.5 * tol
    assert m.s_mm[-1] == pytest.approx(SPEC.geometry.free_length_mm, abs=0.3)


@pytest.mark.slow
@pytest.mark.parametrize("look", LOOKS)
@pytest.mark.parametrize("strip", list(STRIPS))
@pytest.mark.parametrize("root_deg", [-10.0, -4.0, 0.0, 4.0, 10.0])
def test_root_sweep(look, strip, root_deg):
    d, cam, m = _measure(look, strip, root_deg)
    tol = 0.5 if strip == "translucent" else 0.3
    assert np.hypot(*(m.origin_px - d.origin_px)) < tol
    assert np.hypot(*(m.tip_px - d.tip_px)) < 1.5 * tol


@pytest.mark.parametrize("look", [pytest.param(k, marks=pytest.mark.slow) if k != "alu" else k
                                  for k in LOOKS])
def test_root_at_the_block_end(look):
    """The strip leaves at the very end of the face (the block's corner)."""
    root_x = 240.0
    block_x = root_x - 12.0 * 5.0 + 0.5 * 2.1 * 5.0 + 1.0      # strip edge 1 px inside the corner
    d = draw_decay_frame(look, root_deg=6.0, size=(480, 360), root_x=root_x, block_x=block_x,
                         **STRIPS["blue"])
    m = measure_strip(d.image, calibrate_grid(d.image), SPEC)
    assert np.hypot(*(m.origin_px - d.origin_px)) < 0.3


@pytest.mark.parametrize("look", LOOKS)
def test_grid_hidden_by_any_block(look):
    """The grid visibility is ~1 on open paper and ~0 on the block, whatever its colour."""
    d = draw_decay_frame(look, size=(480, 360))
    v = paper_view(d.image, calibrate_grid(d.image))
    assert np.median(v.visibility[5:30, 200:280]) < 0.2            # inside the block
    assert np.median(v.visibility[200:340, 20:150]) > 0.7          # open paper
