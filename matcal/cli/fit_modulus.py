"""``matcal fit-modulus MEDIA --specimen S.toml [--out DIR]``: E from a sag photo or video.

The pipeline is :func:`matcal.pipeline.calibrate_modulus` (frames -> camera
model -> centerlines -> fit of E -> diagnosis -> record); this command parses
the arguments and writes the record + HTML report + PNGs, staged so that a
failure leaves nothing behind.
"""
from __future__ import annotations

import logging
import sys
from pathlib import Path

from ..errors import InputError
from ..pipeline.modulus import END_PX, RESOLUTION_PX, fit_media  # noqa: F401 (re-exported)

__all__ = ["register", "run", "fit_media"]

log = logging.getLogger(__name__)

def register(sub) -> None:
    p = sub.add_parser("fit-modulus", help="Young's modulus from a sag photo or video",
                       description="Fit E to the sag of a horizontal cantilever filmed in front "
                                   "of graph paper (photo, or video: frames fitted jointly), "
                                   "diagnose missing effects, write calibration.json + report.")
    p.add_argument("media", metavar="MEDIA", help="sag photo, video, or image sequence")
    p.add_argument("--specimen", metavar="S.toml", required=True, help="specimen file (test = sag)")
    p.add_argument("--out", metavar="DIR", default=".", help="output directory (default .)")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")
    p.add_argument("--no-diagnose", action="store_true", help="skip the effect diagnosis")
    p.add_argument("--frames", type=int, default=8, metavar="N",
                   help="video: frames measured, evenly spread (default 8)")
    p.add_argument("--model", choices=("solid", "rod"), default="solid",
                   help="forward model: finite-element strip (default) or rod elastica")
    p.set_defaults(func=run)


def _progress(msg: str) -> None:
    sys.stderr.write(f"matcal fit-modulus: {msg}\n")
    sys.stderr.flush()


def run(args) -> int:
    from ..pipeline import calibrate_modulus, check_media, claim_calibration, write_calibration
    from ..specimen import load_specimen

    spec = load_specimen(args.specimen)
    media = check_media(args.media)
    if args.frames < 1:
        raise InputError(f"--frames must be >= 1, got {args.frames}")
    out = claim_calibration(args.out, force=args.force)
    res = calibrate_modulus(media, spec, n_frames=args.frames, model=args.model,
                            diagnose=not args.no_diagnose,
                            command=" ".join(getattr(args, "argv", ["matcal", "fit-modulus",
                                                                    str(media)])),
                            progress=_progress)
    _progress("writing the record and the report ...")
    write_calibration(res.record, out, frame_image=res.frame_image, force=args.force)
    E = res.fit.params["E"]
    print(f"E = {E.value:.5g} Pa ± {E.stderr:.2g} (95 % CI {E.ci95[0]:.5g} .. {E.ci95[1]:.5g}); "
          f"record {out / 'calibration.json'}")
    return 0
