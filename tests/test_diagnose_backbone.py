"""matcal.diagnose.backbone: amplitude-dependent frequency and damping, recovered and named."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from matcal.diagnose import diagnose_decay
from matcal.diagnose.backbone import backbone, backbone_start
from matcal.diagnose.registry import REGISTRY
from matcal.fit.trace import analyse_trace, read_trace

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "reference" / "real"
F0, ZETA0 = 20.0, 0.002


def oscillator(beta=0.0, c_drag=0.0, mu=0.0, a0=1.0, fs=250.0, dur=6.0, noise=2e-3, seed=0):
    """Time-integrated ``q'' + 2 z w q' + w^2 q (1 + beta q^2) + c |q'| q' + mu sign(q') = 0``.

    Not the diagnosis' averaged envelope model: a Duffing spring (softening for
    beta < 0: f(A) = f0 (1 + 3 beta A^2 / 8)), quadratic drag (zeta(A) =
    4 c A / (3 pi)) and dry friction, integrated in time from rest at ``a0``.
    """
    w = 2 * math.pi * F0

    def rhs(_t, y):
        q, v = y
        return [v, -2 * ZETA0 * w * v - w * w * q * (1 + beta * q * q) - c_drag * abs(v) * v
                - mu * math.tanh(v / 1e-3)]
    t = np.arange(0.0, dur, 1 / fs)
    sol = solve_ivp(rhs, (0.0, dur), [a0, 0.0], t_eval=t, rtol=1e-10, atol=1e-12,
                    method="DOP853")
    rng = np.random.default_rng(seed)
    return t, sol.y[0] + noise * a0 * rng.standard_normal(t.size)


def diagnose(t, x):
    an = analyse_trace(t, x, band=(15.0, 25.0), unit="mm")
    return an, diagnose_decay(an.t_s, an.signal, f0_hz=an.frequency_hz,
                              zeta0=an.damping_ratio, unit="mm")


def test_registered_with_range_and_hook():
    e = REGISTRY["backbone"]
    assert e.test == "decay" and e.param.name == "backbone_shift" and e.param.null == 0.0
    assert e.range() == (-0.1, 0.1)
    parts = backbone({"amplitude_mm": 2.0, "backbone_shift": -0.01, "backbone_damping": 0.003,
                      "backbone_exponent": 2.0}, 100.0)
    assert parts["dfreq"](2.0) == pytest.approx(-0.01) and parts["dfreq"](1.0) == pytest.approx(-0.0025)
    assert parts["rate"](1.0) == pytest.approx(0.003 * 100.0 * 1.0 * 0.25)


@pytest.mark.parametrize("shift", [-0.01, pytest.param(-0.03, marks=pytest.mark.slow)])
def test_softening_backbone_is_recovered_and_named(shift):
    """A softening Duffing spring, time-integrated: f(A) = f0 (1 + 3 beta A^2 / 8)."""
    beta = 8 * shift / 3                                 # shift at A = 1
    an, d = diagnose(*oscillator(beta=beta))
    names = [e.name for e in d.effects]
    assert names and names[0] == "backbone", d.summary()
    assert "coulomb_friction" not in names
    p = d.after.params
    a0 = p["amplitude_mm"]                               # the analysed window's start
    assert p["backbone_shift"] == pytest.approx(3 * beta * a0 ** 2 / 8, rel=0.05)
    assert p["backbone_exponent"] == pytest.approx(2.0, abs=0.1)
    assert p["backbone_damping"] < 0.05 * ZETA0          # no amplitude-dependent damping
    assert p["damping_ratio"] == pytest.approx(ZETA0, rel=0.05)
    assert p["frequency_hz"] == pytest.approx(F0 * math.sqrt(1 - ZETA0 ** 2), rel=1e-3)
    assert d.after.rms < 0.2 * d.before.rms
    assert d.effects[0].extra["passed"]["signature"]["frequency_hz"]["ratio"] > 1


@pytest.mark.parametrize("seed", [3, pytest.param(4, marks=pytest.mark.slow)])
def test_softening_backbone_signature_resolved_over_noise_seeds(seed):
    """-1 % at A = 1, other noise draws: the backbone's own signature stands out."""
    _, d = diagnose(*oscillator(beta=-0.08 / 3, seed=seed))
    assert [e.name for e in d.effects][:1] == ["backbone"], d.summary()
    assert d.effects[0].extra["passed"]["signature"]["resolved"]


@pytest.mark.parametrize("seed", [1, pytest.param(2, marks=pytest.mark.slow)])
def test_linear_decay_does_not_get_a_backbone(seed):
    _, d = diagnose(*oscillator(seed=seed))
    assert "backbone" not in [e.name for e in d.effects], d.summary()


def test_drag_decay_is_not_a_backbone():
    """Quadratic drag: zeta grows with amplitude but the frequency does not move."""
    _, d = diagnose(*oscillator(c_drag=0.003 * 3 * math.pi / 4))
    names = [e.name for e in d.effects]
    assert "backbone" not in names, d.summary()


def test_friction_decay_is_not_a_backbone():
    """Dry friction: equivalent zeta rises as the amplitude falls -- the opposite signature."""
    _, d = diagnose(*oscillator(mu=0.02 * (2 * math.pi * F0) ** 2 * 0.01, dur=6.0))
    names = [e.name for e in d.effects]
    assert "backbone" not in names, d.summary()


def test_start_from_the_measured_backbone():
    t, x = oscillator(beta=-0.08 / 3, noise=0.0)
    s = backbone_start(t, x - x.mean(), {"frequency_hz": F0, "amplitude_mm": 1.0})
    assert s["backbone_shift"] < 0 and s["frequency_hz"] == pytest.approx(F0, rel=5e-3)


@pytest.mark.slow
def test_real_lms_record_gets_the_backbone_not_friction():
    """shared/reference/real/lms_decay.csv: f rises ~0.8 %, zeta falls as the decay proceeds."""
    if not (REAL / "lms_decay.csv").is_file():
        pytest.skip(f"real reference data not found at {REAL}")
    tr = read_trace(REAL / "lms_decay.csv")
    an = analyse_trace(tr.t_s, tr.x, band=(143.9, 163.9), kind=tr.kind, unit=tr.unit)
    d = diagnose_decay(an.t_s, an.signal, f0_hz=an.frequency_hz, zeta0=an.damping_ratio,
                       unit=an.unit)
    names = [e.name for e in d.effects]
    assert names[0] == "backbone" and "coulomb_friction" not in names, d.summary()
    p = d.after.params
    assert -0.02 < p["backbone_shift"] < -0.004          # softening, ~1 % at the start
    assert p["backbone_damping"] > 0 and p["damping_ratio"] > 5e-4
    assert d.after.rms < 0.2 * d.before.rms


@pytest.mark.parametrize("z1,n,kappa,zeta", [(0.003, 0.9, -0.01, 0.0014), (0.0, 2.0, -0.02, 0.002),
                                             (0.004, 0.5, 0.01, 0.0)])
def test_closed_form_is_the_integrated_model(z1, n, kappa, zeta):
    from matcal.diagnose.decayterms import decay_signal
    t = np.linspace(0.0, 3.0, 3000)
    p = {"offset_mm": 0.0, "amplitude_mm": 2.0, "phase_rad": 0.3, "frequency_hz": 20.0,
         "damping_ratio": zeta, "backbone_shift": kappa, "backbone_damping": z1,
         "backbone_exponent": n}
    w = 2 * math.pi * 20.0 / math.sqrt(1 - zeta ** 2)
    h = backbone(p, w)
    closed = decay_signal(t, p, [h])
    integrated = decay_signal(t, p, [{k: v for k, v in h.items() if k != "closed"}])
    np.testing.assert_allclose(closed, integrated, atol=2e-6 * 2.0)


def test_friction_swing_ends_at_zero_amplitude():
    """With dry friction the integrated envelope stops at A = 0 (and stays there)."""
    from matcal.diagnose.decayterms import decay_signal
    t = np.linspace(0.0, 4.0, 800)
    p = {"offset_mm": 0.0, "amplitude_mm": 1.0, "phase_rad": 0.0, "frequency_hz": 5.0,
         "damping_ratio": 0.001, "backbone_shift": -0.01, "backbone_damping": 0.001,
         "backbone_exponent": 1.0}
    w = 2 * math.pi * 5.0
    y = decay_signal(t, p, [backbone(p, w), {"fric_f": 0.5}])
    assert np.all(np.isfinite(y)) and np.all(y[t > 2.5] == 0.0)
