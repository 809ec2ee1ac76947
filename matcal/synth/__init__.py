"""Synthetic experiments with known truth: graph paper, clamp and strip seen by a camera.

>>> from matcal.synth import render_sag, SynthCamera          # doctest: +SKIP
>>> truth = render_sag(spec, centerline_mm, "sag.png")        # doctest: +SKIP
>>> truth.tip_px, truth.data["scale"]["mm_per_px_paper"]      # doctest: +SKIP

See docs/synth.md for the truth file and the effects.
"""
from .camera import SynthCamera
from .effects import EFFECTS, parse_effects
from .render import (Truth, default_camera, load_truth, render_decay, render_sag,
                     truth_path)
from .scene import RenderOptions, Scene, default_scene

__all__ = ["SynthCamera", "Scene", "RenderOptions", "default_scene", "default_camera",
           "render_sag", "render_decay", "Truth", "load_truth", "truth_path",
           "EFFECTS", "parse_effects"]
