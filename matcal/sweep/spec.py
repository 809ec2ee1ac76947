"""The sweep specification (``SPEC.toml``): parse, check, expand into tasks.

```toml
kind = "fin"                      # modulus | damping | fin | bell
media = "data/*_sag.jpg"          # calibrations: a glob or a list (one task per file)
specimen = "specimens/{stem}.toml"  # calibrations: {stem} = the media file's stem
[base]                            # values every task shares
calibration = "calibrations/moldstar30/damping/calibration.json"
[grid]                            # Cartesian product of the lists
period_s = [1.0, 1.25]
[[tasks]]                         # and/or an explicit list (each crossed with the grid)
amplitude_deg = 5.0
[plot]                            # optional: x column of the summary plot, y figures
x = "thickness_mm"
```
Relative paths are taken from the spec file's folder. Everything is checked
before any task starts; a bad spec is one :class:`~matcal.errors.InputError`
line naming the key. Each task is keyed by a hash of its kind and inputs
(files by their sha256), so a re-run finds the tasks already done.
"""
from __future__ import annotations

import glob
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError
from .kinds import KINDS, TYPE_WORDS, Kind

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

__all__ = ["Task", "SweepSpec", "load_spec", "parse_spec", "TOP_KEYS"]

#: keys a spec may have at its top level
TOP_KEYS = ("kind", "media", "specimen", "base", "grid", "tasks", "plot")


@dataclass(frozen=True)
class Task:
    """One pipeline run of a sweep.

    Attributes
    ----------
    kind : str
    params : dict      every parameter of the kind (defaults filled, paths absolute)
    shown : dict       the values the spec set, as written (the results table's columns)
    key : str          sha256 (hex) of the kind and inputs (files by content)
    """

    kind: str
    params: dict
    shown: dict
    key: str

    @property
    def name(self) -> str:
        """Directory name of the task's outputs: ``<kind>-<12 hex>``."""
        return f"{self.kind}-{self.key[:12]}"


@dataclass(frozen=True)
class SweepSpec:
    """A checked sweep: its tasks, the parameters that vary, the plot choice."""

    kind: str
    tasks: tuple
    swept: tuple
    path: Path | None = None
    plot_x: str | None = None
    plot_y: tuple = field(default_factory=tuple)


def load_spec(path) -> SweepSpec:
    """Read, check and expand a sweep spec file (InputError on anything wrong)."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"sweep spec not found: {p}")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{p}: not a valid TOML file ({exc})") from None
    try:
        return parse_spec(data, base_dir=p.parent, path=p)
    except InputError as exc:
        raise InputError(f"{p}: {exc}") from None


def parse_spec(data: dict, base_dir=".", path=None) -> SweepSpec:
    """Check and expand a parsed spec (a dict as from TOML)."""
    unknown = [k for k in data if k not in TOP_KEYS]
    if unknown:
        raise InputError(f"unknown key {unknown[0]!r} (known: {', '.join(TOP_KEYS)})")
    kind = data.get("kind")
    if kind not in KINDS:
        raise InputError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
    k = KINDS[kind]
    base_dir = Path(base_dir)
    base = _table(data, "base")
    grid = _table(data, "grid")
    listed = data.get("tasks", [{}])
    if not isinstance(listed, list) or not all(isinstance(t, dict) for t in listed):
        raise InputError("tasks must be an array of tables ([[tasks]])")
    if not listed:
        raise InputError("tasks is empty: nothing to run")
    for name, values in grid.items():
        if not isinstance(values, list):
            raise InputError(f"grid.{name} must be a list of values")
        if not values:
            raise InputError(f"grid.{name} is empty: nothing to run")
    for where, table in [("base", base), ("grid", grid)] + [(f"tasks[{i}]", t)
                                                            for i, t in enumerate(listed)]:
        for name in table:
            if name not in k.params:
                raise InputError(f"unknown {kind} parameter {where}.{name!r} "
                                 f"(known: {', '.join(k.params)})")
    sugar = {}
    if "specimen" in data:
        sugar["specimen"] = data["specimen"]
    media = _media(data, k, base_dir)
    combos = [dict(zip(grid, vals)) for vals in itertools.product(*grid.values())]
    raw = []
    for m in media:
        for t in listed:
            for c in combos:
                shown = {**sugar, **base, **t, **c}
                if m is not None:
                    shown["media"] = m
                raw.append(shown)
    hashes: dict = {}
    tasks, seen = [], set()
    for shown in raw:
        task = _task(k, shown, base_dir, hashes)
        if task.key not in seen:
            seen.add(task.key)
            tasks.append(task)
    for task in tasks:
        k.check(task.params)
    swept = _swept(tasks)
    plot = _table(data, "plot")
    extra = [n for n in plot if n not in ("x", "y")]
    if extra:
        raise InputError(f"unknown key plot.{extra[0]!r} (known: x, y)")
    y = plot.get("y", [])
    y = [y] if isinstance(y, str) else y
    if not isinstance(plot.get("x", ""), str) or not all(isinstance(v, str) for v in y):
        raise InputError("plot.x must be a column name and plot.y a list of column names")
    return SweepSpec(kind, tuple(tasks), swept, path, plot.get("x"), tuple(y))


def _swept(tasks) -> tuple:
    """Parameters whose value varies over the tasks; one of each set that varies in step."""
    out, seen = [], set()
    for n in dict.fromkeys(x for t in tasks for x in t.shown):
        vals = [json.dumps(t.shown.get(n), default=str) for t in tasks]
        first = {v: i for i, v in reversed(list(enumerate(vals)))}
        pattern = tuple(first[v] for v in vals)          # which tasks share a value
        if len(first) > 1 and pattern not in seen:
            seen.add(pattern)
            out.append(n)
    return tuple(out)


def _table(data: dict, name: str) -> dict:
    t = data.get(name, {})
    if not isinstance(t, dict):
        raise InputError(f"{name} must be a table ([{name}])")
    return t


def _media(data: dict, kind: Kind, base_dir: Path) -> list:
    """The media files of a calibration sweep (as written, relative to the spec), or [None]."""
    if "media" not in data:
        if kind.media and "media" not in _table(data, "grid") and "media" not in _table(data, "base") \
                and not any("media" in t for t in data.get("tasks", [])):
            raise InputError(f"a {kind.name} sweep needs media (a glob or a list of files)")
        return [None]
    if not kind.media:
        raise InputError(f"media is for calibration sweeps (modulus, damping), not {kind.name}")
    items = data["media"]
    items = [items] if isinstance(items, str) else items
    if not isinstance(items, list) or not items or not all(isinstance(i, str) for i in items):
        raise InputError("media must be a glob or a non-empty list of file names")
    out = []
    for item in items:
        if any(ch in item for ch in "*?["):
            hits = sorted(glob.glob(str(base_dir / item)))
            if not hits:
                raise InputError(f"media {item!r} matches no file")
            out += [str(Path(h).relative_to(base_dir)) if Path(h).is_relative_to(base_dir) else h
                    for h in hits]
        else:
            if not (base_dir / item).is_file():
                raise InputError(f"media not found: {base_dir / item}")
            out.append(item)
    return out


def _value(kind: Kind, name: str, v, base_dir: Path, stem: str | None):
    """One parameter value checked against its type; paths made absolute."""
    p = kind.params[name]
    bad = InputError(f"{name} must be {TYPE_WORDS[p.type]}, got {v!r}")
    if p.type == "path":
        if not isinstance(v, str):
            raise bad
        if "{stem}" in v:
            if stem is None:
                raise InputError(f"{name}: {{stem}} needs media")
            v = v.replace("{stem}", stem)
        return str((base_dir / v).resolve())
    if p.type in ("float", "int"):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or \
                (p.type == "int" and not isinstance(v, int)) or not math.isfinite(v):
            raise bad
        return float(v) if p.type == "float" else int(v)
    if p.type == "bool":
        if not isinstance(v, bool):
            raise bad
        return v
    if p.type == "band":
        if not (isinstance(v, list) and len(v) == 2 and all(
                isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):
            raise bad
        return [float(x) for x in v]
    if not isinstance(v, str):
        raise bad
    if p.choices and v not in p.choices:
        raise InputError(f"{name} must be one of {', '.join(p.choices)}, got {v!r}")
    return v


def _task(kind: Kind, shown: dict, base_dir: Path, hashes: dict) -> Task:
    stem = Path(shown["media"]).stem if isinstance(shown.get("media"), str) else None
    params = {n: p.default for n, p in kind.params.items()}
    for n, v in shown.items():
        params[n] = _value(kind, n, v, base_dir, stem)
    missing = [n for n, p in kind.params.items() if p.required and params[n] is None]
    if missing:
        raise InputError(f"a {kind.name} task needs {missing[0]!r}")
    if kind.media and isinstance(shown.get("specimen"), str) and "{stem}" in shown["specimen"]:
        shown = dict(shown, specimen=shown["specimen"].replace("{stem}", stem or ""))
    ident = {"kind": kind.name}
    for n, v in sorted(params.items()):
        if v is not None and kind.params[n].type == "path":
            ident[n] = _sha256(v, n, hashes)
        else:
            ident[n] = v
    key = hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()
    return Task(kind.name, params, shown, key)


def _sha256(path: str, name: str, cache: dict) -> str:
    from ..record import sha256_file

    if path not in cache:
        if not Path(path).is_file():
            what = {"media": "media", "specimen": "specimen file",
                    "calibration": "calibration record", "modulus": "modulus record",
                    "margin_calibration": "margin calibration record"}.get(name, f"{name} file")
            raise InputError(f"{what} not found: {path}")
        cache[path] = sha256_file(path)
    return cache[path]
