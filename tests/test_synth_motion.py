"""matcal.synth.motion: modal ODEs against closed-form solutions and envelope laws."""
from __future__ import annotations

import numpy as np
import pytest

from matcal.errors import InputError
from matcal.synth.motion import decay_motion, modal_response, normalise_shapes, rayleigh_zeta

OMEGA = 2 * np.pi / 0.425          # Mold Star 30, 95 mm (thesis period)


def _peaks(t, q):
    """Sub-sample maxima of a sampled signal (parabola through the 3 samples)."""
    i = np.nonzero((q[1:-1] > q[:-2]) & (q[1:-1] >= q[2:]))[0] + 1
    a, b, c = q[i - 1], q[i], q[i + 1]
    d = 0.5 * (a - c) / (a - 2 * b + c)
    dt = t[1] - t[0]
    return t[i] + d * dt, b - 0.25 * (a - c) * d


@pytest.mark.parametrize("zeta, A", [(0.0138, 11.5), (0.05, 3.0), (0.0, 8.0)])
def test_linear_mode_is_the_damped_sinusoid(zeta, A):
    t = np.linspace(0.0, 2.0, 4001)
    q, v = modal_response(t, OMEGA, zeta, A)
    wd = OMEGA * np.sqrt(1 - zeta ** 2)
    exact = A * np.exp(-zeta * OMEGA * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta ** 2)
                                             * np.sin(wd * t))
    assert np.max(np.abs(q - exact)) < 1e-4 * A
    dexact = -A * OMEGA / np.sqrt(1 - zeta ** 2) * np.exp(-zeta * OMEGA * t) * np.sin(wd * t)
    assert np.max(np.abs(v - dexact)) < 1e-4 * A * OMEGA


@pytest.mark.parametrize("mu", [10.0, 40.0])
def test_coulomb_amplitude_drops_by_4mu_over_omega2_per_cycle(mu):
    t = np.linspace(0.0, 3.0, 30001)
    q, _ = modal_response(t, OMEGA, 0.0, 11.5, coulomb_friction=mu)
    _, amp = _peaks(t, q)
    step = np.diff(amp)
    assert len(step) >= 3
    assert np.allclose(step, -4 * mu / OMEGA ** 2, rtol=1e-4)
    # it ends stuck inside the dead band |q| <= mu/omega^2, at rest
    if amp[-1] < 4 * mu / OMEGA ** 2:
        assert abs(q[-1]) <= mu / OMEGA ** 2 + 1e-9


def test_coulomb_sticks_inside_dead_band():
    t = np.linspace(0.0, 4.0, 8001)
    mu = 200.0                                  # dead band 0.92 mm
    q, v = modal_response(t, OMEGA, 0.0, 5.0, coulomb_friction=mu)
    assert abs(q[-1]) <= mu / OMEGA ** 2 + 1e-9 and v[-1] == 0.0
    assert np.all(q[-100:] == q[-1])


@pytest.mark.parametrize("cd", [0.005, 0.02])
def test_quadratic_drag_inverse_amplitude_grows_linearly(cd):
    """First-order averaging: d(1/A)/dt = 4 c_d omega / (3 pi); small c_d*A keeps it exact."""
    t = np.linspace(0.0, 4.0, 40001)
    q, _ = modal_response(t, OMEGA, 0.0, 11.5, air_drag=cd)
    tp, amp = _peaks(t, q)
    inv = 1.0 / amp
    slope, icpt = np.polyfit(tp, inv, 1)
    assert slope == pytest.approx(4 * cd * OMEGA / (3 * np.pi), rel=0.01)
    assert np.max(np.abs(inv - (slope * tp + icpt))) < 0.01 * (inv[-1] - inv[0])
    # and it is not viscous: the log decrement grows with amplitude
    dec = np.log(amp[:-1] / amp[1:])
    assert dec[0] > 1.5 * dec[-1]


def _hanging(L=95.0, n=41):
    s = np.linspace(0, L, n)
    static = np.column_stack([np.zeros(n), -s])
    x = s / L
    m1 = np.column_stack([x ** 2 * (3 - x) / 2, np.zeros(n)])
    m2 = np.column_stack([np.sin(np.pi * x) * x + x ** 3, np.zeros(n)])
    return static, np.stack([m1, m2 * 0.3])


def test_decay_motion_superposes_modes_and_keeps_arc_length():
    static, shapes = _hanging()
    om = np.array([OMEGA, 6.1 * OMEGA])
    mot = decay_motion(static, shapes, om, 0.01, release_mm=10.0, duration_s=0.5,
                       effects=["second_mode=0.2"], inextensible=False)
    sh = normalise_shapes(shapes)
    assert np.allclose(mot.q_mm[0], [10.0, 2.0])
    assert np.allclose(mot.centerlines_mm, static + np.einsum("tk,knd->tnd", mot.q_mm, sh))
    assert mot.tip_mm[0, 0] == pytest.approx(12.0)
    ext = decay_motion(static, shapes, om, 0.01, 10.0, 0.5, effects=["second_mode=0.2"])
    seg0 = np.hypot(*np.diff(static, axis=0).T)
    seg = np.hypot(*np.diff(ext.centerlines_mm, axis=1).transpose(2, 0, 1))
    assert np.allclose(seg, seg0, rtol=1e-12)
    assert ext.tip_mm[0, 1] > static[-1, 1] + 0.1          # the swung tip rises


def test_decay_motion_bad_input():
    static, shapes = _hanging()
    with pytest.raises(InputError, match="second_mode"):
        decay_motion(static, shapes[:1], [OMEGA], 0.01, 10.0, 0.5, effects={"second_mode": 0.1})
    with pytest.raises(InputError, match="unknown effect"):
        decay_motion(static, shapes, [OMEGA, 2 * OMEGA], 0.01, 10.0, 0.5, effects=["drag=1"])
    with pytest.raises(InputError, match="zeta"):
        decay_motion(static, shapes, [OMEGA, 2 * OMEGA], -0.1, 10.0, 0.5)


def test_rayleigh_zeta_convention():
    om, share = np.array([10.0, 60.0]), np.array([0.3, 0.8])
    z = rayleigh_zeta(om, share, 0.2, 0.001)
    assert np.allclose(z, 0.2 / (2 * om) + 0.001 * share * om / 2)


@pytest.mark.slow
def test_modal_superposition_tracks_the_full_transient():
    """Small release (3 mm on 95 mm): modal motion vs matcal.solid.simulate_decay.

    The transient starts from a tip pull (not the pure mode-1 shape), so the
    traces differ by the higher-mode content; the period and the decay agree.
    """
    from matcal.solid import Rayleigh, StripModel, simulate_decay
    from matcal.specimen import load_specimen
    from matcal.synth.motion import decay_from_solid
    from conftest import SPECIMENS

    spec = load_specimen(SPECIMENS / "moldstar30_decay95.toml")
    full = simulate_decay(StripModel.from_specimen(spec), 1e6, damping=Rayleigh(0.4, 0.0),
                          release_mm=3.0, duration_s=1.3, steps_per_period=120)
    mot = decay_from_solid(spec, 1e6, 3.0, 1.3, rayleigh=(0.4, 0.0), n_modes=3)

    def crossings(t, x):
        i = np.nonzero((x[:-1] > 0) & (x[1:] <= 0))[0]
        return t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])

    T_full = np.diff(crossings(full.t_s, full.tip_mm[:, 0])).mean()
    T_modal = np.diff(crossings(mot.t_s, mot.tip_mm[:, 0])).mean()
    assert T_modal == pytest.approx(T_full, rel=5e-3)
    x = np.interp(full.t_s, mot.t_s, mot.tip_mm[:, 0])
    assert np.sqrt(np.mean((x - full.tip_mm[:, 0]) ** 2)) < 0.08 * 3.0
