"""`matcal fsi fin|bell`: run length (fractional cycles, --t-end), progress with ETA, warnings.

The FSI itself is replaced by a recorder here (a real coarse step takes seconds);
the staging of a real run is in tests/test_fsi_fin.py and tests/test_atomic.py.
"""
from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from matcal.cli import build_parser, main
from matcal.cli.fsi import Progress, format_duration, positive_float
from matcal.fsi.coupling import StepInfo

from conftest import REPO

CAL = REPO / "calibrations"


@pytest.mark.parametrize("text, value", [("1", 1.0), ("0.25", 0.25), ("2.5", 2.5), ("1e-1", 0.1)])
def test_positive_float_accepts_fractions(text, value):
    assert positive_float(text) == value


@pytest.mark.parametrize("text", ["0", "-1", "nan", "inf", "two"])
def test_positive_float_refuses(text):
    with pytest.raises(argparse.ArgumentTypeError):
        positive_float(text)


@pytest.mark.parametrize("case", ["fin", "bell"])
def test_cycles_and_t_end_parse_and_exclude(case, capsys):
    p = build_parser()
    a = p.parse_args(["fsi", case, "--calibration", "c.json", "--cycles", "0.5", "--out", "o"])
    assert (a.cycles, a.t_end) == (0.5, None)
    a = p.parse_args(["fsi", case, "--calibration", "c.json", "--t-end", "0.1", "--out", "o"])
    assert (a.cycles, a.t_end) == (None, 0.1)
    with pytest.raises(SystemExit) as e:
        p.parse_args(["fsi", case, "--calibration", "c.json", "--cycles", "1", "--t-end", "1",
                      "--out", "o"])
    assert e.value.code == 2 and "not allowed with" in capsys.readouterr().err


@pytest.mark.parametrize("seconds, text", [(0.4, "0 s"), (35.2, "35 s"), (250, "4 min 10 s"),
                                           (7500, "2 h 05 min")])
def test_format_duration(seconds, text):
    assert format_duration(seconds) == text


def _info(k, n, t, wall=1.0):
    return StepInfo(t, 3, 1, 0.9, 1e-9, wall, step=k, n_steps=n)


def test_progress_counts_steps_and_estimates_from_recent_steps():
    """A slow first step (factorisation) does not dominate the ETA: the rate is the recent one."""
    clock = iter([20.0, 22.0, 24.0, 26.0]).__next__       # first step 20 s, then 2 s each
    bar = Progress("matcal fsi fin", clock=clock, window=2)
    lines = [bar.line(_info(k, 10, 0.0125 * k, 20.0 if k == 1 else 2.0), ", tip = (1, 2) mm")
             for k in range(1, 5)]
    assert lines[0].startswith("matcal fsi fin: step 1/10, t = 0.0125 s, 3 iterations, 20.0 s, "
                               "tip = (1, 2) mm, ETA 3 min 00 s")
    assert "step 4/10" in lines[3] and lines[3].endswith(", ETA 12 s\n")   # 6 steps x 2 s
    assert all(ln.count("\n") == 1 for ln in lines)
    last = Progress("x", clock=lambda: 1.0).line(_info(10, 10, 0.125))
    assert "ETA" not in last and "step 10/10" in last


class _Recorder:
    """Stands in for matcal.pipeline.run_fin / run_bell: records the call, reports 3 steps."""

    def __init__(self, case):
        self.case, self.calls = case, []

    def __call__(self, record, *, out_dir, cycles, progress, **kw):
        from types import SimpleNamespace
        self.calls.append(dict(cycles=cycles, out_dir=out_dir, **kw))
        for k in (1, 2, 3):
            info = _info(k, 3, 0.01 * k)
            progress(info, np.array([90.0, 1.0])) if self.case == "fin" else \
                progress(info, 0.01, np.array([100.0, -20.0]))
        return SimpleNamespace(n_steps=3, n_dofs=100, wall_s=np.ones(3), out_dir=out_dir)


@pytest.fixture(params=["fin", "bell"])
def fake_run(request, monkeypatch):
    import matcal.pipeline as pl
    rec = _Recorder(request.param)
    monkeypatch.setattr(pl, f"run_{request.param}", rec)
    return rec


@pytest.mark.parametrize("length, cycles", [(["--cycles", "0.5"], 0.5), (["--t-end", "0.25"], None),
                                            ([], 1.0)])
def test_cli_passes_fractional_length_and_prints_steps(fake_run, tmp_path, capsys, length, cycles):
    from matcal.fsi.cases.bell import BellSetup
    from matcal.fsi.cases.fin import FinSetup
    period = FinSetup().period_s if fake_run.case == "fin" else BellSetup().gait.cycle_s
    argv = ["fsi", fake_run.case, "--calibration", str(CAL / "moldstar30/damping/calibration.json"),
            *length, "--out", str(tmp_path / "o")]
    assert main(argv) == 0
    got = fake_run.calls[0]["cycles"]
    assert got == pytest.approx(cycles if cycles is not None else 0.25 / period)
    err = capsys.readouterr().err
    assert "step 1/3" in err and "ETA" in err and "step 3/3" in err
    assert "warning" not in err                       # damped records (bell: bundled margin)


def test_cli_under_one_step_is_one_line(tmp_path, capsys):
    code = main(["fsi", "fin", "--calibration", str(CAL / "moldstar30/damping/calibration.json"),
                 "--cycles", "0.001", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "less than one time step" in err[0]
    assert not (tmp_path / "o").exists()


def test_modulus_only_record_warns_undamped(fake_run, tmp_path, capsys):
    rec = CAL / "moldstar30/modulus/calibration.json"
    assert json.loads(rec.read_text())["model"]["damping"] is None
    margin = ["--margin-calibration", str(CAL / "ecoflex30/damping/calibration.json")] \
        if fake_run.case == "bell" else []
    assert main(["fsi", fake_run.case, "--calibration", str(rec), *margin, "--cycles", "0.1",
                 "--out", str(tmp_path / "o")]) == 0
    warn = [ln for ln in capsys.readouterr().err.splitlines() if "warning" in ln]
    assert len(warn) == 1 and "has no damping" in warn[0] and str(rec) in warn[0]


def test_interrupt_names_the_partial_outputs(monkeypatch, tmp_path, capsys):
    import matcal.pipeline as pl

    def stopped(record, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(pl, "run_fin", stopped)
    out = tmp_path / "o"
    code = main(["fsi", "fin", "--calibration", str(CAL / "moldstar30/damping/calibration.json"),
                 "--cycles", "0.1", "--out", str(out)])
    err = capsys.readouterr().err.splitlines()
    assert code == 130 and err[-1] == "matcal: interrupted"
    assert f"outputs so far in {out / '.matcal-partial'} (a re-run starts afresh)" in err[-2]
