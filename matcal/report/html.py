"""The HTML calibration report: page assembly, tables, provenance.

:func:`write_report` turns a calibration record (``matcal.record``) into
``report.html`` — self-contained (figures embedded as base64 PNG, inline CSS)
with the same PNGs written beside it. All text from the record is escaped.
The plain-word texts (:func:`summary_lines`, :func:`diagnosis_sentence`,
:func:`format_value`, :func:`determination`) live in
:mod:`matcal.report.text`, the figures (:func:`render_figures`) in
:mod:`matcal.report.figures`; both are re-exported here.
"""
from __future__ import annotations

import base64
import logging
from html import escape
from pathlib import Path
from typing import Mapping

import numpy as np

from ..atomic import atomic_write_text, check_writable
from ..errors import InputError
from ..record import validate_record
from . import plots
from .figures import FIGURE_NAMES, render_figures
from .text import (PARAM_TEXT, determination, diagnosis_sentence, evidence, format_value,
                   interval_text, is_material, material_or_all, report_warnings, rms_text,
                   si_text, summary_lines)

__all__ = ["write_report", "render_figures", "render_html", "summary_lines", "citation",
           "diagnosis_sentence", "format_value", "determination", "REPORT_NAME", "FIGURE_NAMES"]

log = logging.getLogger(__name__)

REPORT_NAME = "report.html"


# ================================================================== entry point
def write_report(record: Mapping, out_dir, frame_image=None, record_dir=None,
                 force: bool = False) -> Path:
    """Render ``out_dir/report.html`` and its PNGs from a calibration record.

    Parameters
    ----------
    record : dict
        A calibration record (validated here).
    out_dir : path
        Where ``report.html`` and the PNGs go (typically an ``OutputDir`` staging path).
    frame_image : (h, w, 3) uint8 BGR ndarray or path, optional
        The reference video frame for the overlay. An array is also saved as
        ``out_dir/frame.png`` (or the record's ``frame_image`` name). Without
        it, the record's ``frame_image`` is looked up relative to ``record_dir``.
    record_dir : path, optional
        Directory of the record file (to resolve ``frame_image``).
    force : bool
        Overwrite existing report files.

    Returns
    -------
    Path of ``report.html``.
    """
    validate_record(record)
    out = Path(out_dir)
    for name in (REPORT_NAME, *FIGURE_NAMES):
        check_writable(out / name, force)
    out.mkdir(parents=True, exist_ok=True)
    notes = []
    frame = _frame(record, out, frame_image, record_dir, notes, force)
    figures = render_figures(record, out, frame)
    html = render_html(record, figures, notes)
    return atomic_write_text(out / REPORT_NAME, html, force=force)


def _frame(record, out, frame_image, record_dir, notes, force):
    """The reference frame as a BGR array, or None (with a note saying why)."""
    import cv2

    if frame_image is not None and not isinstance(frame_image, (str, Path)):
        img = np.asarray(frame_image)
        if img.dtype != np.uint8 or img.ndim not in (2, 3):
            raise InputError("report: frame_image must be a uint8 (h, w) or (h, w, 3) image")
        name = Path(record.get("frame_image") or "frame.png").name
        ok, buf = cv2.imencode(".png", img)
        check_writable(out / name, force)
        (out / name).write_bytes(buf.tobytes())
        return img
    path = frame_image
    if path is None and record.get("frame_image"):
        path = Path(record_dir or ".") / record["frame_image"]
    if path is None:
        return None
    img = cv2.imread(str(path), cv2.IMREAD_COLOR) if Path(path).is_file() else None
    if img is None:
        notes.append(f"reference frame {path} not found or unreadable: overlay not drawn")
        log.warning(notes[-1])
    return img


# ================================================================== HTML
_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:980px;margin:2em auto;
padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.5em;margin-bottom:.2em}h2{font-size:1.15em;border-bottom:1px solid #ddd;
padding-bottom:.2em;margin-top:1.6em}.sub{color:#666;margin-top:0}
table{border-collapse:collapse;margin:.6em 0;font-size:.92em}
th,td{border-bottom:1px solid #e3e3e3;padding:.3em .7em;text-align:left;vertical-align:top}
th{background:#f6f6f6}td.num{font-variant-numeric:tabular-nums;white-space:nowrap}
.summary p{margin:.35em 0}.warn{background:#fff4e0;border-left:4px solid #e69500;padding:.5em 1em}
.ok{background:#eef8ee;border-left:4px solid #3a3;padding:.5em 1em}
.bad{background:#fdeaea;border-left:4px solid #c33;padding:.5em 1em}
figure{margin:1.2em 0}figure img{max-width:100%;border:1px solid #eee}
figcaption{color:#555;font-size:.9em}code{font-size:.88em;word-break:break-all}
"""


def render_html(rec: Mapping, figures: list, notes=()) -> str:
    """The report page (a string) for a record and its rendered figures."""
    e = escape
    sp = rec["specimen"]
    names = [x["name"] for x in rec.get("specimens") or ([sp] if sp else [])]
    title = f"matcal calibration — {' + '.join(names) or 'measurement only'} ({rec['test']})"
    body = [f"<h1>{e(title)}</h1>",
            f"<p class='sub'>{e(rec['provenance']['created'])} · matcal "
            f"{e(rec['provenance']['matcal_version'])} · schema {e(rec['schema'])}</p>",
            "<h2>Summary</h2><div class='summary'>",
            *(f"<p>{e(line)}</p>" for line in summary_lines(rec)), "</div>"]
    warns = report_warnings(rec, notes)
    if warns:
        body.append("<div class='warn'><b>Warnings</b><ul>"
                    + "".join(f"<li>{e(w)}</li>" for w in warns) + "</ul></div>")
    body += _parameter_section(rec) + _diagnosis_section(rec) + _figure_section(figures)
    body += _provenance_section(rec)
    return ("<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
            f"<title>{e(title)}</title><style>{_CSS}</style></head><body>\n"
            + "\n".join(body) + "\n</body></html>\n")


def _parameter_section(rec) -> list:
    e, ps = escape, rec["parameters"]
    if not ps:
        return ["<h2>Parameters</h2><p>No material parameters (measurement only).</p>"]
    rows = []
    for name, p in ps.items():
        ci = p.get("ci95")
        rows.append("<tr>" + "".join([
            f"<td><b>{e(name)}</b></td>", f"<td>{e(PARAM_TEXT.get(name, ''))}</td>",
            f"<td class='num'>{e(format_value(p['value'], p.get('stderr'), p['unit']))}</td>",
            f"<td class='num'>{si_text(p['value'])} {e(p['unit'] if p['unit'] != '1' else '')}</td>",
            f"<td class='num'>{e(interval_text(ci, p['unit'], p['value'], p.get('stderr')))}</td>",
            f"<td>{e(determination(p, name))}</td>"]) + "</tr>")
    out = ["<h2>Parameters</h2><table><tr><th>name</th><th>meaning</th><th>value ± 1σ</th>"
           "<th>value (SI)</th><th>95 % interval</th><th>how well determined</th></tr>",
           *rows, "</table>"]
    for name, p in material_or_all(ps).items():
        b = p["budget"]
        terms = sorted(b.items(), key=lambda kv: -(plots._shares({0: kv[1]}).get(0, 0.0)))
        out.append(f"<p><b>Uncertainty budget of {e(name)}</b></p><table><tr><th>input</th>"
                   "<th>kind</th><th>1σ contribution</th><th>share of variance</th></tr>")
        for k, t in terms:
            t = t if isinstance(t, Mapping) else {"share": t}
            se = t.get("stderr")
            out.append(f"<tr><td>{e(k)}</td><td>{e(str(t.get('kind', '')))}</td>"
                       f"<td class='num'>{e(format_value(se, None, p['unit']) if se else '—')}</td>"
                       f"<td class='num'>{100 * (t.get('share') or 0):.1f} %</td></tr>")
        out.append("</table>")
    return out


def _diagnosis_section(rec) -> list:
    d, e = rec.get("diagnosis"), escape
    if d is None:
        return []
    cls = "bad" if d["unexplained_structure"] else ("ok" if not d["effects"] else "warn")
    out = ["<h2>Diagnosis</h2>", f"<div class='{cls}'>{e(diagnosis_sentence(d))}</div>"]
    if d["effects"]:
        out.append("<table><tr><th>effect</th><th>value</th><th>unit</th><th>ΔBIC</th>"
                   "<th>evidence</th></tr>")
        for x in d["effects"]:
            out.append(f"<tr><td>{e(x['name'])}</td>"
                       f"<td class='num'>{e(format_value(x['value'], x.get('stderr'), ''))}</td>"
                       f"<td>{e(x['unit'])}</td><td class='num'>{x['delta_bic']:.1f}</td>"
                       f"<td>{e(evidence(x['delta_bic']))}</td></tr>")
        out.append("</table>")
    names = sorted(set(d["before"]["parameters"]) | set(d["after"]["parameters"]))
    out.append("<table><tr><th></th><th>before</th><th>after</th></tr>"
               f"<tr><td>residual RMS</td><td class='num'>{e(rms_text(d['before']))}"
               f"</td><td class='num'>{e(rms_text(d['after']))}</td></tr>")
    for n in names:
        unit = rec["parameters"].get(n, {}).get("unit", "")
        b, a = d["before"]["parameters"].get(n), d["after"]["parameters"].get(n)
        like = rec["parameters"].get(n, {}).get("value", a if a is not None else b)
        out.append(f"<tr><td>{e(n)}</td><td class='num'>{e(format_value(b, None, unit, like))}</td>"
                   f"<td class='num'>{e(format_value(a, None, unit, like))}</td></tr>")
    out.append("</table>")
    return out


def _figure_section(figures) -> list:
    if not figures:
        return []
    out = ["<h2>Figures</h2>"]
    for title, path, caption in figures:
        data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
        out.append(f"<figure><img alt='{escape(title)}' src='data:image/png;base64,{data}'>"
                   f"<figcaption><b>{escape(title)}.</b> {escape(caption)} "
                   f"(<a href='{escape(Path(path).name)}'>{escape(Path(path).name)}</a>)"
                   "</figcaption></figure>")
    return out


def citation(rec: Mapping) -> str:
    """One line to cite the record: material values, model, version, time, input hashes."""
    vals = [f"{n} = {format_value(p['value'], p.get('stderr'), p['unit'])}"
            for n, p in rec["parameters"].items() if is_material(n) and not p.get("fixed")
            and p.get("identified", True)]
    m = rec["model"]
    model = ", ".join(x for x in (m["plane"] and f"plane {m['plane']}", m["material"],
                                  m["damping"]) if x)
    meas = rec["measurement"]
    if not vals and meas.get("period_s"):
        vals = [f"T = {meas['period_s']:.5g} s", f"ζ = {meas['damping_ratio']:.4g}"]
    who = f"'{rec['specimen']['name']}'" if rec["specimen"] else "a measurement"
    hashes = ", ".join(i["sha256"][:12] for i in rec["provenance"]["inputs"])
    return (f"{'; '.join(vals) or 'no parameters'}" + (f" (1σ; {model})" if model else "")
            + f" — matcal {rec['provenance']['matcal_version']} calibration of {who}, "
            f"created {rec['provenance']['created']}"
            + (f"; inputs sha256 {hashes}…" if hashes else "") + ".")


def _provenance_section(rec) -> list:
    e, p = escape, rec["provenance"]
    rows = "".join(f"<tr><td><code>{e(i['path'])}</code></td><td><code>{e(i['sha256'])}</code></td></tr>"
                   for i in p["inputs"]) or "<tr><td colspan='2'>none recorded</td></tr>"
    m = rec["model"]
    model = ", ".join(f"{k}: {m[k]}" for k in ("kinematics", "plane", "material", "damping")
                      if m.get(k)) + (f"; effects: {', '.join(m['effects'])}" if m["effects"] else "")
    return ["<h2>Provenance</h2>", f"<p><b>Cite as:</b> {e(citation(rec))}</p><table>",
            f"<tr><th>command</th><td><code>{e(p['command'])}</code></td></tr>",
            f"<tr><th>created (UTC)</th><td>{e(p['created'])}</td></tr>",
            f"<tr><th>matcal</th><td>{e(p['matcal_version'])}</td></tr>",
            f"<tr><th>model</th><td>{e(model or '—')}</td></tr></table>",
            "<table><tr><th>input</th><th>sha256</th></tr>", rows, "</table>"]
