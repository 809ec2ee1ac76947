"""An independent scene generator for testing matcal (a test instrument, not product code).

Written separately from ``matcal.synth``: nothing of its renderer is imported
or copied. The image is formed by ray casting every observed pixel (radial
lens distortion inverted by Newton, then the pinhole ray intersected with the
paper plane Z = 0 or the strip plane Z = h); the graph paper is an analytic
function of the paper coordinates; the strip is a distance field to its
mid-line with analytic (erf) anti-aliasing and closed-form box motion blur.
Physics: the sag from this package's own heavy elastica (``solve_bvp``, plane-
strain D = E h^3 / (12 (1 - nu^2)) per unit width), or matcal.solid's FE
shape on request; the decay from matcal.solid's prestressed modes with the
modal coordinates integrated here.

Stable API
----------
>>> import numpy as np
>>> from indep import (random_look, random_case, render_sag, render_decay,
...                    random_specimen, write_specimen, Effect, random_effect)
>>> rng = np.random.default_rng(0)
>>> look = random_look(rng)                              # a Look (frozen dataclass)
>>> spec = random_specimen(rng, "sag", "Mold Star 30", 1.0e6)   # contract-key dict
>>> img, truth = render_sag(spec, 1.0e6, look, effect=("parallax", 1.02), seed=1)
>>> img.shape[2], truth["effect"]["name"]
(3, 'parallax')

- ``render_sag(spec, E, look, effect=None, seed=0, path=None, duration_s=None,
  fps=15, physics="elastica") -> (image uint8 (h, w, 3), truth dict)``;
  with ``path`` the photo/video and ``<media>.truth.json`` are written
  (suffix from the look's codec: png/jpg, mp4v .mp4, MJPG .avi, avc1 .mp4
  when this OpenCV can write it — ``available_codecs()``).
- ``render_decay(spec, E, look, path, effect=None, seed=0, zeta=0.01,
  rayleigh=None, release_mm=10, duration_s=5, fps=60) -> truth dict``.
- ``random_look(rng, video=False, strip=None, clamp=None, size=None) -> Look``:
  clamp (anodised with screws and split line / bare aluminium / 3D-printed
  white), grid ink, line weights and offset, paper colour and texture, lens
  k1 in [-0.06, 0] (OpenCV convention: radius / focal length) with k2, roll +-1 deg,
  tilt +-2 deg, light gradient, vignetting, PSF, noise, codec, strip colour
  (blue, red, black, white translucent), 1280x720 or 1920x1080, shutter.
- ``random_specimen(rng, test, material, E) -> dict``; ``write_specimen(d, path)``
  writes TOML that ``matcal.specimen.load_specimen`` reads.
- ``Effect(name, value)``, ``random_effect(rng, name)``, ``EFFECTS`` (units,
  meaning: see ``indep.effects``), ``random_case(rng, effect_name, test)``.

Truth keys (both kinds): ``E_Pa``, ``specimen``, ``plane``, ``effect``
(name, value, unit, vocabulary), ``look``, ``camera``, ``mm_per_px_paper``,
``mm_per_px_strip``, ``layout``, ``clamp_edge_px``, ``media``. Sag adds
``s_mm``, ``centerline_mm`` (lab frame, gravity-aligned, clamp edge origin),
``tip_mm``; decay adds ``f_hz`` (FE modes 1-2), ``zeta`` (per mode),
``alpha``/``beta`` (contract Rayleigh convention), ``t_s``, ``tip_mm``
(frames, 2), ``q1_mm``, ``motion``.
"""
from __future__ import annotations

from .cases import random_case
from .effects import DECAY_EFFECTS, EFFECTS, OUT_OF_VOCABULARY, SAG_EFFECTS, Effect, random_effect
from .looks import CLAMP_LOOKS, STRIP_COLOURS, Look, available_codecs, random_look
from .render import as_specimen, render_decay, render_sag
from .specimens import random_modulus, random_specimen, specimen_toml, write_specimen

__all__ = ["render_sag", "render_decay", "random_look", "Look", "Effect", "random_effect",
           "EFFECTS", "SAG_EFFECTS", "DECAY_EFFECTS", "OUT_OF_VOCABULARY", "CLAMP_LOOKS",
           "STRIP_COLOURS", "available_codecs", "random_specimen", "random_modulus",
           "specimen_toml", "write_specimen", "as_specimen", "random_case"]
