"""matcal.fit.trace: reading traces, damped-sinusoid fit, backbone, real data."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from matcal.errors import InputError
from matcal.fit.result import Parameter, least_squares_fit
from matcal.fit.trace import BAND_GAIN_WARN, analyse_trace, dominant_frequency, read_trace

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "reference" / "real"


def damped(t, f_d, zeta, x0=10.0, phase=0.0, offset=0.0):
    """Release-from-rest solution in the contract convention (x0 at t = 0 for phase 0)."""
    wn = 2 * math.pi * f_d / math.sqrt(1 - zeta ** 2)
    psi = math.atan(zeta / math.sqrt(1 - zeta ** 2))
    return (x0 / math.sqrt(1 - zeta ** 2) * np.exp(-zeta * wn * t)
            * np.cos(2 * math.pi * f_d * t - psi + phase) + offset)


@pytest.mark.parametrize("f_d,zeta,noise,fps,dur", [
    (2.353, 0.0138, 0.05, 60.0, 8.0),     # thesis-like video trace, mm
    (2.353, 0.0138, 0.0, 60.0, 8.0),
    (4.1, 0.03, 0.1, 120.0, 5.0),
    (1.2, 0.005, 0.02, 30.0, 20.0),
])
def test_single_mode_period_and_zeta(f_d, zeta, noise, fps, dur):
    rng = np.random.default_rng(7)
    t = np.arange(0.0, dur, 1.0 / fps)
    x = damped(t, f_d, zeta, x0=11.5, offset=0.4) + noise * rng.standard_normal(t.size)
    d = analyse_trace(t, x, unit="mm")
    assert d.period_s == pytest.approx(1.0 / f_d, rel=1e-3)
    assert d.damping_ratio == pytest.approx(zeta, rel=0.03)
    assert d.x0 == pytest.approx(11.5, rel=0.02)
    assert d.offset == pytest.approx(0.4, abs=0.05)
    if noise == 0:
        assert d.damping_ratio == pytest.approx(zeta, rel=1e-4)
        assert abs(d.backbone.damping_ratio / zeta - 1).max() < 0.02
    # the envelope helper uses the contract convention
    np.testing.assert_allclose(d.envelope(d.t_s[:1]), [11.5 / math.sqrt(1 - zeta ** 2)],
                               rtol=0.02)


def test_zeta_interval_covers_truth_over_seeds():
    hits, n = 0, 20
    for seed in range(n):
        rng = np.random.default_rng(seed)
        t = np.arange(0.0, 8.0, 1 / 60)
        x = damped(t, 2.353, 0.0138, 11.5) + 0.1 * rng.standard_normal(t.size)
        d = analyse_trace(t, x)
        lo, hi = d.fit.params["zeta"].ci95
        hits += lo <= 0.0138 <= hi
    assert hits >= 17


def amplitude_dependent_decay(t, f0, kf, z0, cz, a0):
    """Decay with zeta(A) = z0 + cz*A and f(A) = f0*(1 + kf*A), integrated exactly.

    dA/dt = -zeta(A) w A with w = 2 pi f0 has the closed form below; the phase
    is the running integral of 2 pi f(A(t)) on a fine grid.
    """
    w = 2 * math.pi * f0
    e = np.exp(-z0 * w * t)
    A = z0 * a0 * e / (z0 + cz * a0 * (1 - e))
    fine = np.linspace(t[0], t[-1], 20 * t.size)
    ef = np.exp(-z0 * w * fine)
    Af = z0 * a0 * ef / (z0 + cz * a0 * (1 - ef))
    om = 2 * math.pi * f0 * (1 + kf * Af)
    ph = np.concatenate([[0.0], np.cumsum(0.5 * (om[1:] + om[:-1]) * np.diff(fine))])
    return A * np.cos(np.interp(t, fine, ph))


def test_backbone_of_amplitude_dependent_decay():
    f0, kf, z0, cz, a0 = 20.0, 2e-4, 0.002, 1e-4, 40.0
    t = np.arange(0.0, 12.0, 1 / 1000.0)
    x = amplitude_dependent_decay(t, f0, kf, z0, cz, a0)
    d = analyse_trace(t, x)
    bb = d.backbone
    for amp in (30.0, 15.0, 5.0):
        f, z = bb.at(amp)
        assert z == pytest.approx(z0 + cz * amp, rel=0.03)
        assert f == pytest.approx(f0 * (1 + kf * amp), rel=2e-4)
    dep = d.amplitude_dependence
    assert dep.amplitude_dependent
    assert dep.slope == pytest.approx(cz, rel=0.05)
    # the log decrement grows with amplitude, as the diagnosis expects for air drag
    big = d.log_decrement_amplitude > 20
    small = d.log_decrement_amplitude < 8
    assert d.log_decrement[big].mean() > 1.5 * d.log_decrement[small].mean()


def test_linear_decay_is_not_flagged_amplitude_dependent():
    flagged = 0
    for seed in range(10):
        rng = np.random.default_rng(100 + seed)
        t = np.arange(0.0, 8.0, 1 / 60)
        x = damped(t, 2.353, 0.0138, 11.5) + 0.05 * rng.standard_normal(t.size)
        flagged += analyse_trace(t, x).amplitude_dependence.amplitude_dependent
    assert flagged <= 1


def test_multimode_trace_with_band():
    fs = 5000.0
    t = np.arange(0.0, 2.0, 1 / fs)
    rng = np.random.default_rng(3)
    x = (damped(t, 151.0, 0.003, 5.0) + damped(t, 556.0, 0.004, 12.0, phase=1.0)
         + damped(t, 1128.0, 0.002, 4.0, phase=2.0) + 0.05 * rng.standard_normal(t.size))
    # the largest spectral peak: the slowly decaying 151 Hz mode holds the most energy
    assert dominant_frequency(t, x) == pytest.approx(151.0, rel=2e-3)
    d = analyse_trace(t, x, band=(141.0, 161.0), kind="acceleration")
    assert d.period_s == pytest.approx(1 / 151.0, rel=1e-3)
    assert d.damping_ratio == pytest.approx(0.003, rel=0.03)
    f, z = d.backbone.at(2.0)
    assert f == pytest.approx(151.0, rel=1e-3) and z == pytest.approx(0.003, rel=0.05)
    assert not d.amplitude_dependence.amplitude_dependent
    assert d.band_hz == (141.0, 161.0)


@pytest.mark.parametrize("case", ["flat", "noise", "growing", "constant", "short"])
def test_not_a_decay(case):
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 8.0, 1 / 60)
    if case == "flat":            # a sag video's tip: still, with pixel noise and a slow creep
        x = -40.0 + 0.05 * t + 0.03 * rng.standard_normal(t.size)
    elif case == "noise":
        x = rng.standard_normal(t.size)
    elif case == "growing":
        x = damped(t, 2.0, -0.01, 1.0)
    elif case == "constant":
        x = np.full(t.size, 3.0)
    else:
        t, x = t[:10], damped(t[:10], 2.0, 0.01)
    with pytest.raises(InputError, match="decay|samples"):
        analyse_trace(t, x)


@pytest.mark.parametrize("band", [(160.0, 140.0), (0.0, 10.0), (100.0, 3000.0)])
def test_bad_band(band):
    t = np.arange(0.0, 1.0, 1 / 5000.0)
    with pytest.raises(InputError, match="band"):
        analyse_trace(t, damped(t, 150.0, 0.003), band=band)


def test_jittered_timestamps_are_resampled():
    rng = np.random.default_rng(5)
    t = np.arange(0.0, 8.0, 1 / 60) + rng.uniform(-0.002, 0.002, 480)
    t[0] = 0.0
    d = analyse_trace(t, damped(t, 2.353, 0.0138, 11.5))
    assert d.period_s == pytest.approx(1 / 2.353, rel=1e-3)
    assert d.damping_ratio == pytest.approx(0.0138, rel=0.03)


# ------------------------------------------------------------------ real data
def _pff():
    if not (REAL / "lms_decay.csv").is_file():
        pytest.skip(f"real reference data not found at {REAL} (shared/reference/real)")
    ref = json.loads((REAL / "lms_pff_results.json").read_text())["pff"]
    return {k: np.asarray(v) for k, v in ref.items()}


@pytest.fixture(scope="module")
def lms_analysis():
    if not (REAL / "lms_decay.csv").is_file():
        pytest.skip(f"real reference data not found at {REAL} (shared/reference/real)")
    tr = read_trace(REAL / "lms_decay.csv")
    keep = tr.t_s >= 0.0
    return tr, analyse_trace(tr.t_s[keep], tr.x[keep], band=(143.9, 163.9), kind=tr.kind)


@pytest.mark.parametrize("amp", [40.0, 12.0])
def test_real_backbone_agrees_with_published_pff(lms_analysis, amp):
    """Jin et al. (2020) PFF backbone of the same signal, interpolated at amp."""
    ref = _pff()
    o = np.argsort(ref["Amp"])
    f_ref = np.interp(amp, ref["Amp"][o], ref["Freq"][o])
    z_ref = np.interp(amp, ref["Amp"][o], ref["Damp"][o])
    f, z = lms_analysis[1].backbone.at(amp)
    assert f == pytest.approx(f_ref, rel=1e-3)
    assert z == pytest.approx(z_ref, rel=0.15)


def test_real_backbone_at_100_against_filter_free_fit(lms_analysis):
    """At amplitude ~100 the published PFF estimate sits 20-25 % below ours; an
    independent estimate without any band-pass -- a least-squares fit of eight
    damped sinusoids to the raw signal in a window around that amplitude --
    agrees with ours (docs/validation.md)."""
    tr, d = lms_analysis
    win = (tr.t_s >= 0.2) & (tr.t_s < 0.32)
    t, x = tr.t_s[win], tr.x[win]
    tau = t - t.mean()
    from scipy.signal import find_peaks     # start: the 8 largest peaks of this window
    n = 16 * t.size
    spec = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(t.size), n))
    fgrid = np.fft.rfftfreq(n, (t[-1] - t[0]) / (t.size - 1))
    pk, _ = find_peaks(spec, distance=int(30 / fgrid[1]))
    freqs = sorted(fgrid[pk[np.argsort(spec[pk])[::-1][:8]]])

    def basis(p):
        cols = [np.ones_like(tau)]
        for k in range(len(freqs)):
            e = np.exp(-p[2 * k + 1] * 2 * np.pi * p[2 * k] * tau)
            cols += [e * np.cos(2 * np.pi * p[2 * k] * tau), e * np.sin(2 * np.pi * p[2 * k] * tau)]
        return np.column_stack(cols)

    def resid(p):               # variable projection: amplitudes by linear least squares
        B = basis(p)
        return B @ np.linalg.lstsq(B, x, rcond=None)[0] - x

    params = []
    for k, f in enumerate(freqs):
        params += [Parameter(f"f{k}", f, min=f - 15, max=f + 15),
                   Parameter(f"z{k}", 0.003, min=-0.05, max=0.2)]
    res = least_squares_fit(resid, params, raise_on_failure=False)
    B = basis([res.value(p.name) for p in params])
    c = np.linalg.lstsq(B, x, rcond=None)[0]
    k = int(np.argmin([abs(res.value(f"f{i}") - 151.0) for i in range(len(freqs))]))
    amp_ind = math.hypot(c[1 + 2 * k], c[2 + 2 * k])
    f_ind, z_ind = res.value(f"f{k}"), res.value(f"z{k}")
    f, z = d.backbone.at(amp_ind)
    assert 90 < amp_ind < 115
    assert f == pytest.approx(f_ind, rel=2e-4)
    assert z == pytest.approx(z_ind, rel=0.05)


def test_real_decay_is_amplitude_dependent(lms_analysis):
    dep = lms_analysis[1].amplitude_dependence
    assert dep.amplitude_dependent and dep.slope > 0 and dep.p_value < 1e-6


# ------------------------------------------- known backbone at the record start
def impact_decay(zeta_of_a, f_of_a, a0, seed=0, fs=51200.0, dur=2.56, t_impact=3e-4):
    """LMS-like impact record whose backbone is known exactly.

    dA/dt = -zeta(A) 2 pi f(A) A integrated independently (solve_ivp, rtol 1e-10),
    phase = running integral of 2 pi f(A); zero before the impact; modes at 556
    (5x larger), 1128 and 2878 Hz as in the LMS spectrum; white noise 0.5 rms.
    """
    from scipy.integrate import solve_ivp

    t = -0.01 + np.arange(int(round(dur * fs))) / fs
    tau = t[t >= t_impact] - t_impact
    sol = solve_ivp(lambda _, a: -zeta_of_a(a) * 2 * np.pi * f_of_a(a) * a, (0.0, tau[-1]),
                    [a0], t_eval=tau, rtol=1e-10, atol=1e-10, method="DOP853")
    A = sol.y[0]
    om = 2 * np.pi * f_of_a(A)
    y = A * np.cos(np.concatenate([[0.0], np.cumsum(0.5 * (om[1:] + om[:-1]) / fs)]) + 0.4)
    for f, z, amp, p in ((556.0, 0.002, 1100.0, 1.1), (1128.0, 0.003, 350.0, 2.0),
                         (2878.0, 0.004, 120.0, 0.5)):
        y = y + amp * np.exp(-z * 2 * np.pi * f * tau) * np.cos(2 * np.pi * f * tau + p)
    x = np.zeros(t.size)
    x[t >= t_impact] = y
    return t, x + 0.5 * np.random.default_rng(seed).standard_normal(t.size)


def _published_backbone_truth():
    """The published PFF backbone itself as the truth (held flat above A = 110)."""
    ref = _pff()
    o = np.argsort(ref["Amp"])
    a, f, z = ref["Amp"][o], ref["Freq"][o], ref["Damp"][o]
    f70, f110, z110 = (np.interp(70.0, a, f), np.interp(110.0, a, f), np.interp(110.0, a, z))

    def zeta(A):
        return np.where(np.asarray(A) <= 110.0, np.interp(A, a, z), z110)

    def freq(A):
        A = np.asarray(A)
        return np.where(A <= 110.0, np.interp(A, a, f), f110 + (f110 - f70) / 40.0 * (A - 110.0))
    return zeta, freq


@pytest.mark.parametrize("truth,seed", [("lms-like", 0), ("lms-like", 1), ("published", 2)])
def test_backbone_at_record_start_recovers_known_truth(truth, seed):
    """Issue 4 item 7: at amplitude ~100 (0.2-0.3 s after the impact, the first
    backbone points after the filter-edge trim) the backbone must return the
    known damping ratio, whichever it is -- a smooth LMS-like one (zeta 0.0032
    at 100) or the published PFF backbone taken as the truth (zeta 0.00246)."""
    if truth == "lms-like":
        zeta = lambda A: 0.0036 - 0.0024 * np.exp(-np.asarray(A) / 60.0)   # noqa: E731
        freq = lambda A: 151.72 - 0.0107 * np.asarray(A)                    # noqa: E731
    else:
        zeta, freq = _published_backbone_truth()
    t, x = impact_decay(zeta, freq, 220.0, seed=seed)
    bb = analyse_trace(t, x, band=(143.9, 163.9), kind="acceleration").backbone
    assert bb.amplitude.max() > 105.0                 # amplitude 100 is inside the backbone
    for amp, ztol in ((100.0, 0.03), (40.0, 0.03), (12.0, 0.08)):
        f, z = bb.at(amp)
        assert f == pytest.approx(float(freq(amp)), rel=1e-4)
        assert z == pytest.approx(float(zeta(amp)), rel=ztol)


@pytest.fixture(scope="module")
def lms_like_record():
    zeta = lambda A: 0.0036 - 0.0024 * np.exp(-np.asarray(A) / 60.0)   # noqa: E731
    freq = lambda A: 151.72 - 0.0107 * np.asarray(A)                    # noqa: E731
    return (*impact_decay(zeta, freq, 220.0, seed=3), zeta, freq)


@pytest.mark.parametrize("band,warned", [((143.9, 163.9), False), ((145.0, 152.5), True)])
def test_band_edge_warning(lms_like_record, band, warned):
    """A mode sweeping through the sloping edge of a too narrow band (upper corner
    152.5 Hz, mode 150.7-151.7 Hz) gets a biased backbone damping ratio; the
    analysis must say so, and must not for the wide band."""
    t, x, zeta, _ = lms_like_record
    an = analyse_trace(t, x, band=band, kind="acceleration")
    lo_gain, hi_gain = an.band_gain_range
    assert (lo_gain < BAND_GAIN_WARN) is warned
    assert any("sloping edge" in w for w in an.fit.warnings) is warned
    assert an.to_record()["band_gain_range"] == [lo_gain, hi_gain]
    err = np.median(np.abs(an.backbone.damping_ratio / zeta(an.backbone.amplitude) - 1))
    if warned:
        assert err > 0.05          # the warning is deserved: the bias is real
    else:
        assert hi_gain <= 1.0 + 1e-9 and lo_gain > 0.99 and err < 0.02


# ------------------------------------------------- bands without a mode, noise, coarse sampling
def three_modes(fs=5000.0, dur=2.0, seed=3):
    t = np.arange(0.0, dur, 1 / fs)
    rng = np.random.default_rng(seed)
    x = (damped(t, 151.0, 0.003, 5.0) + damped(t, 556.0, 0.004, 12.0, phase=1.0)
         + damped(t, 1128.0, 0.002, 4.0, phase=2.0) + 0.05 * rng.standard_normal(t.size))
    return t, x


@pytest.mark.parametrize("band", [(300.0, 400.0), (600.0, 700.0), (700.0, 900.0), (1500.0, 1800.0)])
def test_band_without_a_mode_fails_naming_the_peaks(band):
    t, x = three_modes()
    with pytest.raises(InputError) as exc:
        analyse_trace(t, x, band=band)
    msg = str(exc.value)
    assert f"no mode in the band {band[0]:.4g}:{band[1]:.4g} Hz" in msg
    assert "556" in msg and "151" in msg and "\n" not in msg


@pytest.mark.parametrize("band,f", [((141.0, 161.0), 151.0), ((540.0, 575.0), 556.0),
                                    ((1100.0, 1160.0), 1128.0)])
def test_band_with_a_mode_still_passes(band, f):
    t, x = three_modes()
    assert analyse_trace(t, x, band=band).frequency_hz == pytest.approx(f, rel=1e-3)


def test_backbone_stops_at_the_noise_floor():
    """A decay recorded far into the noise: backbone points are the mode's, not the noise's."""
    fs, noise = 20000.0, 1e-3
    t = np.arange(0.0, 1.0, 1 / fs)
    x = damped(t, 700.0, 0.005, 5.0) + noise * np.random.default_rng(4).standard_normal(t.size)
    d = analyse_trace(t, x, band=(650.0, 750.0))
    in_band = noise * math.sqrt(2 * 100.0 / fs)          # white-noise RMS in a 100 Hz band
    assert d.backbone.amplitude.min() > 3 * in_band
    assert d.band_gain_range[0] > BAND_GAIN_WARN          # no false band-edge warning
    strong = d.backbone.amplitude > 100 * in_band          # local 2-cycle fits: noisy below
    assert strong.sum() > 0.5 * strong.size
    np.testing.assert_allclose(d.backbone.damping_ratio[strong], 0.005, rtol=0.15)
    assert np.median(d.backbone.damping_ratio) == pytest.approx(0.005, rel=0.03)
    np.testing.assert_allclose(d.backbone.frequency_hz[strong], 700.0, rtol=1e-3)
    np.testing.assert_allclose(d.backbone.frequency_hz, 700.0, rtol=1e-2)


@pytest.mark.parametrize("samples_per_cycle", [5.3, 7.0, 21.6])
def test_coarsely_sampled_mode(samples_per_cycle):
    f = 1897.6
    fs = samples_per_cycle * f
    t = np.arange(0.0, 0.3, 1 / fs)
    x = damped(t, f, 0.0031, 20.0) + 0.01 * np.random.default_rng(5).standard_normal(t.size)
    d = analyse_trace(t, x, band=(1850.0, 1950.0))
    assert d.frequency_hz == pytest.approx(f, rel=2e-4)
    assert d.damping_ratio == pytest.approx(0.0031, rel=0.03)


def test_non_finite_backbone_points_are_dropped():
    from matcal.fit.trace import _backbone, _finite_backbone
    tp = np.arange(12) * 0.5e-3
    vp = 5.0 * np.exp(-tp * 20.0) * (-1.0) ** np.arange(12)
    vp[6] = 0.0                                           # a zero extremum: ln|v| = -inf
    raw = _backbone(tp, vp, 2)
    assert not np.all(np.isfinite(raw.damping_ratio))
    bb, dropped = _finite_backbone(raw)
    assert dropped == 5 and bb.t_s.size == raw.t_s.size - 5
    assert all(np.all(np.isfinite(v)) for v in (bb.amplitude, bb.frequency_hz, bb.damping_ratio))


def _nonfinite(o):
    if isinstance(o, dict):
        return any(_nonfinite(v) for v in o.values())
    if isinstance(o, (list, tuple)):
        return any(_nonfinite(v) for v in o)
    return isinstance(o, float) and not math.isfinite(o)


def test_camera_like_trace_gives_a_finite_measurement():
    """A 15 kHz, 3 750-sample displacement record of a 695 Hz mode under pixel noise,
    rigid-body sway and a second mode, analysed with --band 670:720: every number of
    the measurement block is finite."""
    fs = 15000.0
    t = np.arange(3750) / fs
    rng = np.random.default_rng(6)
    x = (damped(t, 695.0, 0.0046, 0.05) + damped(t, 1897.6, 0.0031, 0.02, phase=1.0)
         + 2.0 * np.sin(2 * np.pi * 18.0 * t + 1.0) + 0.002 * rng.standard_normal(t.size))
    d = analyse_trace(t, np.round(x / 0.001) * 0.001, band=(670.0, 720.0), unit="mm")
    assert d.frequency_hz == pytest.approx(695.0, rel=1e-3)
    assert d.damping_ratio == pytest.approx(0.0046, rel=0.1)
    rec = d.to_record()
    assert not _nonfinite(rec)
    json.dumps(rec, allow_nan=False)


# ------------------------------------------------- the second real decay (ladisk bar)
#: the authors' LSCF results (shared/reference/real/README.md): band, f (Hz), zeta range
LADISK_MODES = {1: ((670.0, 720.0), 695.0, (0.0046, 0.0047)),
                2: ((1850.0, 1950.0), 1897.6, (0.0031, 0.0031))}


@pytest.fixture(scope="module")
def ladisk_trace():
    p = REAL / "ladisk" / "accel_decay.csv"
    if not p.is_file():
        pytest.skip(f"real reference data not found at {p}")
    return read_trace(p)


@pytest.mark.parametrize("mode", [1, 2])
def test_real_bar_modes_agree_with_published_lscf(ladisk_trace, mode):
    band, f_ref, (z_lo, z_hi) = LADISK_MODES[mode]
    d = analyse_trace(ladisk_trace.t_s, ladisk_trace.x, band=band, kind="acceleration")
    assert abs(d.natural_frequency_hz / f_ref - 1) < 2e-3
    assert z_lo * 0.9 < d.damping_ratio < z_hi * 1.1
    assert d.band_gain_range[0] > BAND_GAIN_WARN          # backbone inside the band, noise cut


def test_shipped_excerpt_matches_the_full_record(ladisk_trace):
    """data/traces/ladisk_bar_accel.csv (10 kHz, 0.5 s) gives what the 50 kHz record gives."""
    ex = read_trace(Path(__file__).resolve().parents[1] / "data" / "traces" / "ladisk_bar_accel.csv")
    assert ex.kind == "acceleration" and ex.unit == "m/s^2"
    for band, _, _ in LADISK_MODES.values():
        a = analyse_trace(ex.t_s, ex.x, band=band)
        b = analyse_trace(ladisk_trace.t_s, ladisk_trace.x, band=band)
        assert a.frequency_hz == pytest.approx(b.frequency_hz, rel=1e-5)
        assert a.damping_ratio == pytest.approx(b.damping_ratio, rel=5e-3)
