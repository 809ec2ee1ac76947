"""``matcal demo``: the main job, end to end, on the bundled data.

It runs the released pipelines (:mod:`matcal.pipeline`) with the settings of
the commands a user would type (it prints them):

1. ``matcal fit-modulus`` on the bundled Mold Star 30 sag photo,
2. ``matcal fit-damping`` on the two bundled Mold Star 30 decay videos
   (95 mm and 85 mm free length, so Rayleigh alpha and beta are identifiable),
   using the modulus record of step 1,

then prints what was found next to the truth the synthetic media were
rendered with (``data/manifest.json``; full truth in the ``*.truth.json`` sidecars).
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from ..errors import InputError

__all__ = ["register", "run", "bundled_data_dir"]


def bundled_data_dir() -> Path:
    """The bundled ``data/`` folder (package data, see :mod:`matcal.bundled`)."""
    from ..bundled import data_dir
    return data_dir()


def register(sub) -> None:
    p = sub.add_parser("demo", help="run the main job on the bundled data",
                       description=__doc__.splitlines()[0])
    p.add_argument("--out", default="out/demo", help="output directory (default out/demo)")
    p.add_argument("--data", default=None, help="data folder (default: the bundled data)")
    p.add_argument("--force", action="store_true", help="overwrite an earlier demo's outputs")
    p.set_defaults(func=run)


def _steps(data: Path, out: Path, force: bool) -> list[tuple[str, list[str], object]]:
    """(what, equivalent command line, call) per step; each call returns its record path."""
    from ..pipeline import calibrate_damping, calibrate_modulus, claim_calibration, write_calibration

    spec = data / "specimens"
    f = ["--force"] if force else []
    sag, sag_spec = data / "moldstar30_sag.jpg", spec / "moldstar30_sag.toml"
    decays = [data / "moldstar30_decay95.mp4", data / "moldstar30_decay85.mp4"]
    decay_specs = [spec / "moldstar30_decay95.toml", spec / "moldstar30_decay85.toml"]
    mod_out, dam_out = out / "moldstar30-modulus", out / "moldstar30-damping"
    mod_argv = ["fit-modulus", str(sag), "--specimen", str(sag_spec), "--out", str(mod_out), *f]
    dam_argv = ["fit-damping", *map(str, decays),
                "--specimen", str(decay_specs[0]), "--specimen", str(decay_specs[1]),
                "--modulus", str(mod_out / "calibration.json"),
                "--model", "rayleigh", "--out", str(dam_out), *f]

    def modulus():
        claim_calibration(mod_out, force)
        res = calibrate_modulus(sag, sag_spec, command="matcal " + " ".join(mod_argv))
        return write_calibration(res.record, mod_out, frame_image=res.frame_image, force=force)

    def damping():
        claim_calibration(dam_out, force)
        res = calibrate_damping(decays, decay_specs, model="rayleigh",
                                modulus=mod_out / "calibration.json",
                                command="matcal " + " ".join(dam_argv))
        return write_calibration(res.record, dam_out, force=force)

    return [("Young's modulus from the sag photo", mod_argv, modulus),
            ("damping from two decay videos (95 mm and 85 mm free length)", dam_argv, damping)]


def _truth(media: Path) -> dict:
    """Rendering parameters of a bundled file, from ``data/manifest.json``."""
    p = media.parent / "manifest.json"
    if not p.is_file():
        return {}
    return json.loads(p.read_text()).get(media.name, {})


def _fmt_param(rec: dict, name: str) -> str:
    from ..record import record_parameters

    q = record_parameters(rec).get(name)
    if q is None:
        return f"{name}: not fitted"
    if q.stderr is None:
        return f"{name} = {q.value:.4g} {q.unit} (not identifiable from these data)"
    return f"{name} = {q.value:.4g} ± {q.stderr:.2g} {q.unit}"


def run(args) -> int:
    data = Path(args.data) if args.data else bundled_data_dir()
    out = Path(args.out)
    if not (data / "specimens").is_dir():
        raise InputError(f"bundled data not found in {data} (use --data DIR)")
    t_all = time.perf_counter()
    steps = _steps(data, out, args.force)
    for i, (what, argv, call) in enumerate(steps, 1):
        sys.stderr.write(f"[{i}/{len(steps)}] {what}: matcal {' '.join(argv)}\n")
        t0 = time.perf_counter()
        call()
        sys.stderr.write(f"      done in {time.perf_counter() - t0:.1f} s\n")
    _summary(data, out)
    sys.stdout.write(f"demo finished in {time.perf_counter() - t_all:.1f} s; "
                     f"open {out / 'moldstar30-modulus' / 'report.html'} and "
                     f"{out / 'moldstar30-damping' / 'report.html'}\n")
    return 0


def _summary(data: Path, out: Path) -> None:
    mod = json.loads((out / "moldstar30-modulus" / "calibration.json").read_text())
    dam = json.loads((out / "moldstar30-damping" / "calibration.json").read_text())
    t_sag = _truth(data / "moldstar30_sag.jpg")
    t_dec = _truth(data / "moldstar30_decay95.mp4")
    w = sys.stdout.write
    w("\nMold Star 30 (bundled synthetic media; truth from data/manifest.json)\n")
    w(f"  {_fmt_param(mod, 'E')}")
    E_true = t_sag.get("E_Pa")
    w(f"   [truth {E_true:.4g} Pa]\n" if E_true else "\n")
    diag = mod.get("diagnosis") or {}
    names = [e["name"] for e in diag.get("effects", [])]
    w(f"  diagnosis: {', '.join(names) if names else 'no missing effect found'}"
      f"{'; unexplained structure remains' if diag.get('unexplained_structure') else ''}\n")
    m = dam.get("measurement", {})
    if m.get("period_s"):
        w(f"  period {m['period_s']:.4f} s, damping ratio {m['damping_ratio']:.4f}\n")
    for name in ("alpha", "beta", "tau"):
        if name in dam.get("parameters", {}):
            w(f"  {_fmt_param(dam, name)}\n")
    if "alpha_1_s" in t_dec:
        w(f"  [truth alpha = {t_dec['alpha_1_s']:.4g} 1/s, beta = {t_dec['beta_s']:.4g} s]\n")
