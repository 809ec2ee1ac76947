"""fit.plan: expected uncertainties agree with Monte-Carlo scatter of the real fits."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from conftest import make_specimen
from matcal.fit.geometry import elastica_sag
from matcal.fit.modulus import Centerline, fit_modulus
from matcal.fit.plan import damped_sine_fisher, plan_tests, sag_plan


def _mc_sag(spec, E, L, sigma, seeds):
    s2 = spec.replace(geometry={"clamp_mm": spec.geometry.length_mm - L})
    rod = elastica_sag(s2, E, free_length_mm=L, n=int(round(2 * L)) + 1)
    out = []
    for k in seeds:
        rng = np.random.default_rng(k)
        xy = rod.centerline_mm + rng.normal(0, sigma, rod.centerline_mm.shape)
        out.append(fit_modulus(Centerline(rod.s_mm, xy, np.ones(len(xy))), s2,
                               model="rod").value("E"))
    return np.array(out) / E - 1


def test_sag_plan_stderr_matches_monte_carlo():
    spec = make_specimen("sag")
    sigma, L = 0.3, 40.0
    row = sag_plan(spec, 1e6, [L], sigma_mm=sigma, points_per_mm=2.0)[0]
    rel = _mc_sag(spec, 1e6, L, sigma, range(8))
    emp = float(np.sqrt(np.mean(rel ** 2)))
    assert 0.5 < emp / row.stderr_E_stat_rel < 1.8


@pytest.mark.slow
def test_sag_plan_stderr_matches_monte_carlo_many_seeds():
    spec = make_specimen("sag")
    for L in (30.0, 80.0):
        row = sag_plan(spec, 1e6, [L], sigma_mm=0.3)[0]
        emp = float(np.std(_mc_sag(spec, 1e6, L, 0.3, range(30))))
        assert 0.7 < emp / row.stderr_E_stat_rel < 1.4


def test_decay_fisher_matches_monte_carlo():
    from matcal.diagnose import DecayDiagnosis
    f, z, A, sig, fps, dur = 2.4, 0.0138, 10.0, 0.3, 60.0, 4.0
    sT, sz = damped_sine_fisher(f, z, A, sig, fps, dur)
    t = np.arange(0, dur, 1 / fps)
    clean = A * np.exp(-z * 2 * np.pi * f * t) * np.cos(2 * np.pi * f * t + 0.3)
    Ts, zs = [], []
    for k in range(12):
        x = clean + np.random.default_rng(k).normal(0, sig, t.size)
        tr = DecayDiagnosis(t, x, f0_hz=f, zeta0=z).fit(())
        Ts.append(tr.summary["period_s"])
        zs.append(tr.summary["damping_ratio"])
    assert 0.5 < np.std(Ts) / sT < 1.8
    assert 0.5 < np.std(zs) / sz < 1.8


def test_plan_shape_and_identifiability_trend():
    spec = make_specimen("sag")
    p = plan_tests(spec, 1e6, decay=False)
    rows = p.sag
    assert len(rows) == 10
    # a very short overhang barely droops: E much worse determined than near the best
    best = min(r.stderr_E_stat_rel for r in rows)
    assert rows[0].stderr_E_stat_rel > 10 * best
    # thickness tolerance 0.05/2.1 -> 4.8 % on E is the floor of the total
    assert all(r.stderr_E_total_rel >= 2 * 0.05 / 2.1 for r in rows)
    d = p.to_dict()
    assert json.loads(json.dumps(d))["best"]["overhang_mm"] == p.best_overhang_mm
    assert "sag test" in p.table()


def test_soft_strip_best_overhang_is_short():
    """Ecoflex-like soft strip: the long overhang hangs down; the plan picks a shorter one."""
    spec = make_specimen("sag", material={"density_kg_m3": 1070.0},
                         geometry={"length_mm": 69.0, "thickness_mm": 1.8, "clamp_mm": 30.0})
    rows = plan_tests(spec, 72e3, decay=False).sag
    best = min(rows, key=lambda r: r.stderr_E_stat_rel)
    assert best.overhang_mm < 0.7 * rows[-1].overhang_mm
    assert rows[-1].kappa > 50


def test_decay_plan_uses_prestressed_modes():
    spec = make_specimen("decay")
    p = plan_tests(spec, 1e6)
    assert len(p.decay) == 6
    for r in p.decay:
        assert r.period_s < r.bending_only_period_s          # prestress stiffens
        assert 0 < r.material_share < 1
        assert r.dlnT_dlnE == pytest.approx(-0.5 * r.material_share)
    assert p.rayleigh_pair_mm is not None and p.rayleigh_pair_mm[0] != p.rayleigh_pair_mm[1]
    assert math.isfinite(p.rayleigh_pair_stderr["beta_s"])


def test_cli_plan(tmp_path):
    from matcal.cli import main
    out = tmp_path / "plan.json"
    spec = tmp_path / "s.toml"
    spec.write_text((__import__("conftest").SPECIMENS / "moldstar30_sag.toml").read_text())
    assert main(["plan", str(spec), "--E-guess", "1e6", "--no-decay", "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert len(d["sag"]) == 10 and d["assumptions"]["E_guess_Pa"] == 1e6
    assert main(["plan", str(spec), "--E-guess", "1e6", "--no-decay", "--json", str(out)]) != 0
    assert main(["plan", str(tmp_path / "missing.toml"), "--E-guess", "1e6"]) != 0
