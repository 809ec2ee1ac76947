"""`matcal fit-damping` on sensor traces: the Quickstart line, bands without a mode, NaN."""
from __future__ import annotations

import json
import math
import shlex
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from matcal.cli import main

REPO = Path(__file__).resolve().parents[1]
TRACE = REPO / "data" / "traces" / "ladisk_bar_accel.csv"


def _quickstart_trace_line() -> list[str]:
    lines = [ln.strip() for ln in (REPO / "README.md").read_text().splitlines()
             if ln.strip().startswith("matcal fit-damping") and "traces/" in ln]
    assert len(lines) == 1, lines
    return shlex.split(lines[0])


def test_quickstart_trace_line_runs_as_written(tmp_path, monkeypatch, capsys):
    argv = _quickstart_trace_line()
    (tmp_path / "data").symlink_to(REPO / "data")
    monkeypatch.chdir(tmp_path)
    assert main(argv[1:]) == 0, capsys.readouterr().err
    out = Path(argv[argv.index("--out") + 1])
    rec = json.loads((out / "calibration.json").read_text())
    lo, hi = (float(v) for v in argv[argv.index("--band") + 1].split(":"))
    assert lo < rec["measurement"]["frequency_hz"] < hi
    assert (out / "report.html").is_file()


def test_shipped_trace_is_small_and_licensed():
    assert TRACE.stat().st_size < 300_000
    assert (TRACE.parent / "LICENSE-ladisk").read_text().startswith("MIT License")
    assert "ladisk/ImageBasedModalAnalysisTutorial" in (TRACE.parent / "README.md").read_text()


@pytest.mark.parametrize("band", ["500:600", "1200:1500", "5:15"])
def test_band_without_a_mode_fails_with_one_line(band, tmp_path, capsys):
    out = tmp_path / "cal"
    rc = main(["fit-damping", str(TRACE), "--band", band, "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2
    lines = [ln for ln in err.splitlines() if ln.startswith("matcal: error")]
    assert len(lines) == 1 and "Traceback" not in err
    lo, hi = band.split(":")
    assert f"no mode in the band {lo}:{hi} Hz" in lines[0]
    assert "696 Hz" in lines[0] and "1898 Hz" in lines[0]    # where the modes are
    assert not out.exists()


def test_nan_rows_are_counted(tmp_path, capsys, caplog):
    d = pd.read_csv(TRACE, comment="#")
    d.loc[[100, 2000, 2001], "accel_m_s2"] = np.nan
    p = tmp_path / "lost.csv"
    d.to_csv(p, index=False)
    with caplog.at_level("WARNING"):
        rc = main(["fit-damping", str(p), "--band", "670:720", "--out", str(tmp_path / "o"),
                   "--no-diagnose"])
    assert rc == 0, capsys.readouterr().err
    assert any("lost.csv: 3 of 5000 rows" in r.getMessage() for r in caplog.records)


def test_a_nonfinite_sub_estimate_is_left_out_with_a_warning(tmp_path, capsys, monkeypatch):
    """Whatever piece fails to a NaN, the record is still written -- that piece as null."""
    import matcal.pipeline.damping as fd

    real = fd._diagnosis_block

    def with_nan(extras):
        block = real(extras)
        block["tried"][0]["max_correlation"] = math.nan
        return block

    monkeypatch.setattr(fd, "_diagnosis_block", with_nan)
    out = tmp_path / "o"
    rc = main(["fit-damping", str(TRACE), "--band", "670:720", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 0, err
    assert "non-finite value(s) left out of the record" in err
    assert "diagnosis.tried[0].max_correlation" in err
    rec = json.loads((out / "calibration.json").read_text())
    assert rec["diagnosis"]["tried"][0]["max_correlation"] is None
