"""matcal.record: build -> validate -> write -> load, schema errors, provenance."""
from __future__ import annotations

import copy
import hashlib
import json
import os
import re

import numpy as np
import pytest

from _records import decay_record, measurement_only_record, sag_record
from matcal.errors import InputError
from matcal.record import (EFFECT_NAMES, SCHEMA, build_record, downsample_series,
                           load_record, material_from_record, record_to_json, sha256_file,
                           validate_record, write_record)

REQUIRED = [
    "schema", "specimen", "test", "model", "parameters", "fit", "measurement", "diagnosis",
    "provenance",
    "model.kinematics", "model.plane", "model.material", "model.damping", "model.effects",
    "parameters.E.value", "parameters.E.unit", "parameters.E.stderr", "parameters.E.ci95",
    "fit.residual_rms_mm", "fit.n_points",
    "measurement.scale_mm_per_px", "measurement.period_s", "measurement.damping_ratio",
    "provenance.inputs", "provenance.matcal_version", "provenance.created",
    "provenance.command",
]
DIAG_REQUIRED = [
    "diagnosis.effects", "diagnosis.before", "diagnosis.after",
    "diagnosis.unexplained_structure", "diagnosis.before.residual_rms_mm",
    "diagnosis.after.parameters",
]


def _get_parent(d, dotted):
    keys = dotted.split(".")
    for k in keys[:-1]:
        d = d[k]
    return d, keys[-1]


def _diag():
    return {"effects": [{"name": "parallax", "value": 1.021, "unit": "1", "delta_bic": -310.5}],
            "before": {"residual_rms_mm": 0.41, "parameters": {"E": 0.93e6}},
            "after": {"residual_rms_mm": 0.04, "parameters": {"E": 1.0e6}},
            "unexplained_structure": False}


@pytest.fixture
def inputs(tmp_path):
    p = tmp_path / "sag.png"
    p.write_bytes(os.urandom(3 * 1024 * 1024 + 17))  # several read chunks
    return [p]


# ------------------------------------------------------------------ round trip
@pytest.mark.parametrize("maker", [sag_record, decay_record, measurement_only_record])
def test_round_trip(tmp_path, inputs, maker):
    rec = maker(inputs=inputs)
    path = write_record(rec, tmp_path / "out" / "calibration.json")
    back = load_record(path)
    assert back == json.loads(json.dumps(rec))
    assert back["schema"] == SCHEMA
    assert back["provenance"]["inputs"][0]["path"] == str(inputs[0])


def test_sha256_matches_hashlib(inputs):
    rec = sag_record(inputs=inputs)
    want = hashlib.sha256(inputs[0].read_bytes()).hexdigest()
    assert rec["provenance"]["inputs"][0]["sha256"] == want
    assert sha256_file(inputs[0], chunk=4096) == want


def test_provenance_fields():
    rec = sag_record(command="matcal fit-modulus x.png")
    prov = rec["provenance"]
    assert prov["command"] == "matcal fit-modulus x.png"
    assert prov["created"].endswith("Z") and len(prov["created"]) == 20
    import matcal
    assert prov["matcal_version"] == matcal.__version__


def test_missing_input_file(tmp_path):
    with pytest.raises(InputError, match="input file not found"):
        sag_record(inputs=[tmp_path / "nope.mp4"])


# ------------------------------------------------------------------ required keys
@pytest.mark.parametrize("dotted", REQUIRED)
def test_missing_required_key_is_named(dotted):
    rec = sag_record()
    parent, key = _get_parent(rec, dotted)
    del parent[key]
    with pytest.raises(InputError, match="calibration record: " + re.escape(dotted) + " is missing"):
        validate_record(rec)


@pytest.mark.parametrize("dotted", DIAG_REQUIRED)
def test_missing_diagnosis_key_is_named(dotted):
    rec = sag_record(diagnosis=_diag())
    parent, key = _get_parent(rec, dotted)
    del parent[key]
    with pytest.raises(InputError, match=re.escape(dotted) + " is missing"):
        validate_record(rec)


# ------------------------------------------------------------------ bad values
BAD = [
    ("schema", "matcal.calibration/2", "schema must be"),
    ("test", "stretch", "test must be one of"),
    ("parameters.E.stderr", "12", "parameters.E.stderr must be a number"),
    ("parameters.E.stderr", -1.0, "parameters.E.stderr must be >= 0"),
    ("parameters.E.value", float("nan"), "parameters.E.value must be finite"),
    ("parameters.E.value", True, "parameters.E.value must be a number"),
    ("parameters.E.unit", "MPa", "parameters.E.unit must be 'Pa'"),
    ("parameters.E.ci95", [1.1e6, 1.2e6], "parameters.E.ci95 must bracket the value"),
    ("parameters.E.ci95", [0.9e6], "parameters.E.ci95 must have 2 entries"),
    ("parameters.E", 1.0e6, "parameters.E must be an object"),
    ("model.effects", ["wind"], r"model.effects\[0\] must be one of"),
    ("model.damping", "viscous", "model.damping must be one of"),
    ("model.plane", 3, "model.plane must be a string"),
    ("fit.n_points", 4.5, "fit.n_points must be an integer"),
    ("fit.residual_rms_mm", float("inf"), "fit.residual_rms_mm must be finite"),
    ("measurement.period_s", -0.4, "measurement.period_s must be > 0"),
    ("measurement.backbone", {"amplitude": [1, 2], "frequency_hz": [1],
                              "damping_ratio": [0.1]},
     "measurement.backbone.frequency_hz must have 2 entries"),
    ("provenance.created", "2026-12-12 10:00", "provenance.created must be a UTC time"),
    ("provenance.inputs", [{"path": "a.mp4", "sha256": "xyz"}],
     r"provenance.inputs\[0\].sha256 must be 64"),
    ("specimen.geometry.thickness_mm", -2.0, "specimen is not a valid specimen"),
    ("specimen.setup.test", "decay", "specimen"),
    ("camera.homography_mm_to_px", [[1, 0], [0, 1]], "camera.homography_mm_to_px"),
]


@pytest.mark.parametrize("dotted, value, message", BAD)
def test_bad_value_is_named(dotted, value, message):
    rec = sag_record()
    parent, key = _get_parent(rec, dotted)
    parent[key] = value
    with pytest.raises(InputError, match=message):
        validate_record(rec)


@pytest.mark.parametrize("dotted, value, message", [
    ("diagnosis.effects.0.name", "wind_shear", "diagnosis.effects\\[0\\].name must be one of"),
    ("diagnosis.effects.0.delta_bic", None, "delta_bic must be a number"),
    ("diagnosis.unexplained_structure", "no", "must be true or false"),
    ("diagnosis.before.parameters.E", "0.93e6", "diagnosis.before.parameters.E must be"),
])
def test_bad_diagnosis_value(dotted, value, message):
    rec = sag_record(diagnosis=_diag())
    d = rec
    keys = dotted.split(".")
    for k in keys[:-1]:
        d = d[int(k)] if k.isdigit() else d[k]
    d[keys[-1]] = value
    with pytest.raises(InputError, match=message):
        validate_record(rec)


@pytest.mark.parametrize("effect, message", [
    ({"range": [1.0, 1.111]}, None),
    ({"range": [0.0, None]}, None),                       # unbounded above
    ({"range": [1.03, 1.111]}, "outside its admissible range"),
    ({"range": [1.0]}, "must be \\[lo, hi\\]"),
    ({"range": ["a", 2.0]}, "range\\[0\\] must be a number"),
])
def test_effect_range(effect, message):
    """A named effect carries its admissible range, and its value lies inside it."""
    diag = _diag()
    diag["effects"][0].update(effect)
    if message is None:
        assert validate_record(sag_record(diagnosis=diag))
    else:
        with pytest.raises(InputError, match=message):
            validate_record(sag_record(diagnosis=diag))


@pytest.mark.parametrize("amb, message", [
    ({"names": ["parallax", "clamp_rotation"], "parameters": {"E": [0.98e6, 1.05e6]}}, None),
    ({"names": ["parallax"], "parameters": {}}, "at least two"),
    ({"names": ["parallax", "wobble"], "parameters": {}}, "must be one of"),
    ({"names": ["parallax", "clamp_rotation"], "parameters": {"E": [1.0]}}, "2 entries"),
])
def test_ambiguous_entries(amb, message):
    diag = _diag()
    diag["effects"], diag["ambiguous"] = [], [amb]
    if message is None:
        assert validate_record(sag_record(diagnosis=diag))
    else:
        with pytest.raises(InputError, match=message):
            validate_record(sag_record(diagnosis=diag))


def test_every_effect_name_accepted():
    diag = _diag()
    diag["effects"] = [{"name": n, "value": 1.0, "unit": "1", "delta_bic": -20.0}
                       for n in EFFECT_NAMES]
    rec = sag_record(diagnosis=diag)
    assert rec["model"]["effects"] == []  # the caller's model block wins
    rec2 = sag_record(diagnosis=diag, model={"kinematics": "large-deformation",
                                             "material": "neo-hookean"})
    assert rec2["model"]["effects"] == list(EFFECT_NAMES)  # filled from the diagnosis
    assert rec2["model"]["plane"] == "strain"              # filled from the specimen


def test_extra_keys_welcome():
    rec = sag_record()
    rec["lab"] = {"operator": "x"}
    rec["parameters"]["E"]["correlation"] = {"E": 1.0}
    assert validate_record(rec) is rec


def test_parameter_normalisation():
    class P:  # a FitResult Parameter-like object
        value, stderr, ci95, unit = 0.2, 0.01, None, ""
    rec = decay_record(parameters={"E": 1e6, "alpha": P(), "beta": {"value": 1e-3, "stderr": 1e-4}})
    a, b, e = (rec["parameters"][k] for k in ("alpha", "beta", "E"))
    assert a["unit"] == "1/s" and a["ci95"] == pytest.approx([0.2 - 0.0196, 0.2 + 0.0196], rel=1e-5)
    assert b["unit"] == "s"
    assert e["fixed"] is True and e["stderr"] is None and e["unit"] == "Pa"


# ------------------------------------------------------------------ writing
def test_never_overwrite_without_force(tmp_path):
    p = tmp_path / "calibration.json"
    write_record(sag_record(), p)
    before = p.read_text()
    with pytest.raises(InputError, match="already exists"):
        write_record(decay_record(), p)
    assert p.read_text() == before
    write_record(decay_record(), p, force=True)
    assert load_record(p)["test"] == "decay"


@pytest.mark.parametrize("breakage", ["invalid", "unserialisable"])
def test_failed_write_leaves_nothing(tmp_path, breakage):
    rec = sag_record()
    if breakage == "invalid":
        rec["fit"]["n_points"] = -1
    else:
        rec["lab"] = object()
    with pytest.raises(InputError):
        write_record(rec, tmp_path / "calibration.json")
    assert list(tmp_path.iterdir()) == []


def test_failed_overwrite_keeps_old(tmp_path):
    p = tmp_path / "calibration.json"
    write_record(sag_record(), p)
    old = p.read_text()
    bad = sag_record()
    bad["lab"] = object()
    with pytest.raises(InputError):
        write_record(bad, p, force=True)
    assert p.read_text() == old and sorted(x.name for x in tmp_path.iterdir()) == [p.name]


def test_json_has_no_nan(tmp_path):
    rec = sag_record(series={"gap": np.array([1.0, np.nan, 3.0])})
    text = record_to_json(rec)
    assert "NaN" not in text and json.loads(text)["series"]["gap"] == [1.0, None, 3.0]


# ------------------------------------------------------------------ loading
def test_load_missing(tmp_path):
    with pytest.raises(InputError, match="calibration record not found"):
        load_record(tmp_path / "none.json")


@pytest.mark.parametrize("content, message", [
    (b"{not json", "not valid JSON"),
    (b"\xff\xfe\x00", "not UTF-8"),
    (b'{"schema": "other/1"}', "schema must be 'matcal.calibration/1'"),
    (b"[1, 2]", "record must be an object"),
])
def test_load_bad_file(tmp_path, content, message):
    p = tmp_path / "cal.json"
    p.write_bytes(content)
    with pytest.raises(InputError, match=message) as exc:
        load_record(p)
    assert str(p) in str(exc.value) and "\n" not in str(exc.value)


def test_load_catches_nan_written_by_hand(tmp_path):
    rec = json.loads(record_to_json(sag_record()))
    text = json.dumps(rec).replace('"stderr": 12000.0', '"stderr": NaN')
    p = tmp_path / "cal.json"
    p.write_text(text)
    with pytest.raises(InputError, match="parameters.E.stderr must be finite"):
        load_record(p)


# ------------------------------------------------------------------ series
def test_downsample_keeps_pairs_and_ends():
    t = np.linspace(0, 8, 4801)
    out = downsample_series({"t_s": t, "trace": np.sin(3 * t), "short": [1, 2],
                             "envelope": {"x0": 1.0}, "trace_unit": "mm"}, max_points=500)
    ts, tr = np.array(out["t_s"]), np.array(out["trace"])
    assert len(ts) <= 500 and ts[0] == 0 and ts[-1] == 8
    np.testing.assert_allclose(tr, np.sin(3 * ts), atol=1e-5)  # 7 digits of t
    assert out["short"] == [1, 2] and out["envelope"] == {"x0": 1.0} and out["trace_unit"] == "mm"


def test_record_json_stays_small():
    t = np.linspace(0, 10, 600 * 60)
    rec = decay_record(series={"t_s": t, "trace": np.sin(t), "trace_fit": np.sin(t)})
    assert len(record_to_json(rec)) < 200_000


def test_two_specimens_kept(specimen_factory):
    a = specimen_factory("decay")
    b = a.replace(geometry={"clamp_mm": 20.0})
    rec = decay_record(specimen=[a, b])
    assert rec["specimen"] == a.to_dict()
    assert [s["geometry"]["clamp_mm"] for s in rec["specimens"]] == [10.0, 20.0]


# ------------------------------------------------------------------ material for FSI
def test_material_from_record():
    m = material_from_record(decay_record())
    E, nu, rho, damping = m
    assert (E, nu, rho) == (1.0e6, 0.49, 1120.0)
    assert damping == {"model": "rayleigh", "alpha": 0.2, "beta": 1.0e-3}
    assert material_from_record(sag_record()).damping is None


def test_material_from_measurement_only_refused():
    with pytest.raises(InputError, match="measurement only"):
        material_from_record(measurement_only_record())
    rec = copy.deepcopy(decay_record())
    del rec["parameters"]["E"]
    with pytest.raises(InputError, match="no parameters.E"):
        material_from_record(rec)


# ------------------------------------------------------------------ from a FitResult
def test_build_from_fit_result():
    from matcal.fit.result import Parameter, least_squares_fit
    rng = np.random.default_rng(1)
    t = np.linspace(0, 1, 200)
    y = 2.0 * t + 0.5 + rng.normal(0, 0.01, t.size)
    res = least_squares_fit(lambda p: p[0] * t + p[1] - y,
                            [Parameter("E", 1.0, unit="Pa"), Parameter("b", 0.0, unit="mm")])
    res = res.with_input_uncertainty("thickness", {"E": 1.0}, 0.05, "mm")
    rec = sag_record(parameters=res, fit=res)
    E = rec["parameters"]["E"]
    assert E["value"] == pytest.approx(res.value("E")) and E["stderr"] == pytest.approx(res.stderr("E"))
    shares = {k: v["share"] for k, v in E["budget"].items()}
    assert set(shares) == {"statistical", "thickness"} and sum(shares.values()) == pytest.approx(1.0)
    assert shares["thickness"] > 0.9  # 0.05 vs a ~1e-3 statistical stderr
    assert E["identifiability"]["determined"] in (True, False)
    assert rec["fit"]["n_points"] == 200


def test_undetermined_parameter_may_have_null_stderr():
    rec = decay_record()
    rec["parameters"]["beta"].update(stderr=None, ci95=None, identified=False)
    validate_record(rec)
    rec["parameters"]["beta"]["identified"] = True
    with pytest.raises(InputError, match="parameters.beta.stderr must be a number"):
        validate_record(rec)


def test_bad_budget_share():
    rec = sag_record()
    rec["parameters"]["E"]["budget"]["thickness"]["share"] = "most"
    with pytest.raises(InputError, match="parameters.E.budget.thickness.share must be a number"):
        validate_record(rec)


@pytest.mark.parametrize("with_series", [True, False])
def test_json_text_round_trips(with_series):
    rec = decay_record()
    if not with_series:
        del rec["series"]
    text = record_to_json(rec)
    assert json.loads(text) == rec
    assert ('"series": {' in text) == with_series


def test_downsample_keeps_envelope_of_fast_oscillation():
    """384 cycles in 131072 samples: stride thinning aliases, min/max keeps the envelope."""
    t = np.arange(131072) / 51200.0
    env = 70.0 * np.exp(-2.0 * t)
    x = env * np.cos(2 * np.pi * 151.3 * t)
    out = downsample_series({"t_s": t, "trace": x, "trace_fit": x}, max_points=1500)
    ts, xs = np.array(out["t_s"]), np.array(out["trace"])
    assert len(ts) <= 1500 and np.all(np.diff(ts) > 0)
    np.testing.assert_allclose(out["trace_fit"], xs)             # pairs kept
    # in every 0.05 s window (7.6 cycles) the kept peaks equal the true peaks
    win = (t // 0.05).astype(int)
    wins = (ts // 0.05).astype(int)
    true_max = np.array([x[win == w].max() for w in np.unique(wins)])
    kept_max = np.array([xs[wins == w].max() for w in np.unique(wins)])
    np.testing.assert_allclose(kept_max, true_max, rtol=2e-3)
    # whereas a uniform stride (87 samples, 0.26 cycles) misses them by 4 % (median)
    rows = np.linspace(0, x.size - 1, 1500).round().astype(int)
    stride_max = np.array([x[rows][win[rows] == w].max() for w in np.unique(wins)])
    assert np.median(stride_max / true_max) < 0.98 and np.min(stride_max / true_max) < 0.95


def test_diagnosis_in_other_units_gets_null_mm():
    from matcal.report.html import diagnosis_sentence
    diag = {"effects": [{"name": "air_drag", "value": 0.02, "unit": "1/(m/s^2)", "stderr": None,
                         "delta_bic": -40.0}],
            "before": {"residual_rms_m/s^2": 0.5, "parameters": {"damping_ratio": float("nan")}},
            "after": {"residual_rms_m/s^2": 0.1, "parameters": {"damping_ratio": 0.0028}},
            "unexplained_structure": False}
    rec = measurement_only_record()
    rec = build_record(None, "decay", {}, {}, rec["fit"], rec["measurement"], diagnosis=diag)
    b = rec["diagnosis"]["before"]
    assert b["residual_rms_mm"] is None and b["residual_rms_m/s^2"] == 0.5
    assert b["parameters"]["damping_ratio"] is None
    assert "residual RMS 0.5 → 0.1 m/s^2" in diagnosis_sentence(rec["diagnosis"])


def test_fit_lab_to_paper_recovers_a_known_map():
    from matcal.record import fit_lab_to_paper
    th = 0.3
    A = np.array([[-np.cos(th), np.sin(th), 41.0], [np.sin(th), np.cos(th), -7.5], [0, 0, 1]])
    lab = np.random.default_rng(2).uniform(-50, 50, (40, 2))
    paper = lab @ A[:2, :2].T + A[:2, 2]
    np.testing.assert_allclose(fit_lab_to_paper(lab, paper), A, atol=1e-10)
    with pytest.raises(InputError, match=">= 3 finite point pairs"):
        fit_lab_to_paper(lab[:2], paper[:2])


CONTRACT_EXAMPLE = """
{
  "schema": "matcal.calibration/1",
  "specimen": SPEC,
  "test": "sag",
  "model": { "kinematics": "large-deformation", "plane": "strain", "material": "neo-hookean",
             "damping": null, "effects": ["parallax"] },
  "parameters": {
    "E": { "value": 1.0e6, "unit": "Pa", "stderr": 1.2e4, "ci95": [0.976e6, 1.024e6] }
  },
  "fit": { "residual_rms_mm": 0.04, "n_points": 412 },
  "measurement": { "scale_mm_per_px": 0.1012, "period_s": null, "damping_ratio": null },
  "diagnosis": {
    "effects": [ { "name": "parallax", "value": 1.021, "unit": "1", "delta_bic": -310.5 } ],
    "before": { "residual_rms_mm": 0.41, "parameters": { "E": 0.93e6 } },
    "after":  { "residual_rms_mm": 0.04, "parameters": { "E": 1.0e6 } },
    "unexplained_structure": false
  },
  "provenance": { "inputs": [ { "path": "sag.mp4", "sha256": "HASH" } ],
                  "matcal_version": "0.1.0", "created": "2026-12-12T10:00:00Z",
                  "command": "matcal fit-modulus sag.mp4" }
}
"""


def test_contract_example_is_valid(specimen_factory, tmp_path):
    """The record exactly as the project contract writes it validates, loads and renders."""
    text = CONTRACT_EXAMPLE.replace("SPEC", json.dumps(specimen_factory("sag").to_dict()))
    text = text.replace("HASH", hashlib.sha256(b"x").hexdigest())
    rec = json.loads(text)
    assert validate_record(rec) is rec
    decay = json.loads(text.replace('"test": "sag"', '"test": "decay"'))
    decay["specimen"] = specimen_factory("decay").to_dict()
    decay["measurement"] = {"period_s": 0.4212, "damping_ratio": 0.0139, "scale_mm_per_px": 0.1,
                            "backbone": {"amplitude": [11.0, 9.0], "frequency_hz": [2.37, 2.38],
                                         "damping_ratio": [0.0140, 0.0138]}}
    decay["model"]["damping"] = "rayleigh"
    decay["parameters"].update(alpha={"value": 0.2, "unit": "1/s", "stderr": 0.01,
                                      "ci95": [0.18, 0.22]},
                               beta={"value": 1e-3, "unit": "s", "stderr": 1e-4,
                                     "ci95": [8e-4, 1.2e-3]})
    validate_record(decay)
    p = tmp_path / "cal.json"
    p.write_text(json.dumps(rec))
    assert load_record(p) == rec
