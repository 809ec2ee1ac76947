"""diagnose.stats: noise floor, runs / Ljung-Box tests, effective n, BIC."""
from __future__ import annotations

import numpy as np
import pytest

from matcal.diagnose.stats import (assess_structure, bic, effective_n, ljung_box, noise_floor,
                                   runs_test)


@pytest.mark.parametrize("sigma", [0.01, 0.3])
def test_noise_floor_ignores_smooth_structure(sigma):
    rng = np.random.default_rng(0)
    s = np.linspace(0, 1, 800)
    r = 2.0 * np.sin(3 * s) + rng.normal(0, sigma, s.size)
    assert noise_floor(r, order=s) == pytest.approx(sigma, rel=0.1)
    # the order matters: shuffled input sorted by its key gives the same floor
    p = rng.permutation(s.size)
    assert noise_floor(r[p], order=s[p]) == pytest.approx(noise_floor(r, order=s))


def test_tests_accept_white_and_reject_structure():
    rng = np.random.default_rng(1)
    white = rng.normal(0, 1, 500)
    assert runs_test(white) > 0.01 and ljung_box(white) > 0.01
    assert not assess_structure(white).structured
    x = np.linspace(0, 6, 500)
    bumpy = white * 0.1 + np.sin(x)
    assert runs_test(bumpy) < 1e-6 and ljung_box(bumpy) < 1e-6
    st = assess_structure(bumpy)
    assert st.structured and st.ratio > 3


def test_false_alarm_rate_of_structure_test():
    rng = np.random.default_rng(2)
    alarms = sum(assess_structure(rng.normal(0, 1, 300)).structured for _ in range(200))
    assert alarms <= 4        # nominal rate ~ 2 x 1e-3


def test_effective_n_and_bic():
    rng = np.random.default_rng(3)
    white = rng.normal(0, 1, 2000)
    assert effective_n(white) == pytest.approx(2000, rel=0.1)
    ar = np.zeros(2000)
    for i in range(1, 2000):
        ar[i] = 0.8 * ar[i - 1] + white[i]
    assert effective_n(ar) == pytest.approx(2000 * 0.2 / 1.8, rel=0.15)
    assert bic(10.0, 100, 2) - bic(10.0, 100, 1) == pytest.approx(np.log(100))


def test_effective_frames():
    from matcal.diagnose.loop import effective_frames
    rng = np.random.default_rng(4)
    base = rng.normal(0, 1, 200)
    same = [base + rng.normal(0, 0.01, 200) for _ in range(8)]
    assert effective_frames(same) == pytest.approx(1.0, abs=0.05)
    indep = [rng.normal(0, 1, 200) for _ in range(8)]
    assert effective_frames(indep) > 6.0
    assert effective_frames([base]) == 1.0
