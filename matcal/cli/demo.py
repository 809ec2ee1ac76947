"""``matcal demo``: the main job, end to end, on the bundled data.

It runs the released commands exactly as a user would type them:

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
    """The repository's ``data/`` folder (matcal is installed from its checkout)."""
    return Path(__file__).resolve().parents[2] / "data"


def register(sub) -> None:
    p = sub.add_parser("demo", help="run the main job on the bundled data",
                       description=__doc__.splitlines()[0])
    p.add_argument("--out", default="out/demo", help="output directory (default out/demo)")
    p.add_argument("--data", default=None, help="bundled data folder (default: the repo's data/)")
    p.add_argument("--force", action="store_true", help="overwrite an earlier demo's outputs")
    p.set_defaults(func=run)


def _steps(data: Path, out: Path, force: bool) -> list[tuple[str, list[str]]]:
    spec = data / "specimens"
    f = ["--force"] if force else []
    return [
        ("Young's modulus from the sag photo",
         ["fit-modulus", str(data / "moldstar30_sag.jpg"),
          "--specimen", str(spec / "moldstar30_sag.toml"),
          "--out", str(out / "moldstar30-modulus"), *f]),
        ("damping from two decay videos (95 mm and 85 mm free length)",
         ["fit-damping", str(data / "moldstar30_decay95.mp4"), str(data / "moldstar30_decay85.mp4"),
          "--specimen", str(spec / "moldstar30_decay95.toml"),
          "--specimen", str(spec / "moldstar30_decay85.toml"),
          "--modulus", str(out / "moldstar30-modulus" / "calibration.json"),
          "--model", "rayleigh", "--out", str(out / "moldstar30-damping"), *f]),
    ]


def _truth(media: Path) -> dict:
    """Rendering parameters of a bundled file, from ``data/manifest.json``."""
    p = media.parent / "manifest.json"
    if not p.is_file():
        return {}
    return json.loads(p.read_text()).get(media.name, {})


def _fmt_param(rec: dict, name: str) -> str:
    par = rec.get("parameters", {}).get(name)
    if not par:
        return f"{name}: not fitted"
    v, se, unit = par.get("value"), par.get("stderr"), par.get("unit", "")
    if se is None:
        return f"{name} = {v:.4g} {unit} (not identifiable from these data)"
    return f"{name} = {v:.4g} ± {se:.2g} {unit}"


def run(args) -> int:
    from . import build_parser

    data = Path(args.data) if args.data else bundled_data_dir()
    out = Path(args.out)
    if not (data / "specimens").is_dir():
        raise InputError(f"bundled data not found in {data} (use --data DIR)")
    parser = build_parser()
    t_all = time.perf_counter()
    for i, (what, argv) in enumerate(_steps(data, out, args.force), 1):
        sys.stderr.write(f"[{i}/2] {what}: matcal {' '.join(argv)}\n")
        t0 = time.perf_counter()
        sub_args = parser.parse_args(argv)
        sub_args.argv = ["matcal", *argv]
        sub_args.debug = args.debug
        rc = int(sub_args.func(sub_args) or 0)
        if rc:
            return rc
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
