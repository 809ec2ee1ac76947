"""`matcal sweep`: a LocalCluster of two worker processes, bad input, an unreachable scheduler."""
import time

import pandas as pd
import pytest

from matcal.cli import main

from conftest import write_decay_trace


@pytest.fixture
def spec(tmp_path):
    for i, z in enumerate((0.015, 0.025, 0.035)):
        write_decay_trace(tmp_path / f"decay{i}.csv", zeta=z, seed=i)
    p = tmp_path / "spec.toml"
    p.write_text('kind = "damping"\nmedia = "decay*.csv"\n[base]\ndiagnose = false\n')
    return p


def test_sweep_on_two_worker_processes(spec, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "2"]) == 0
    cap = capsys.readouterr()
    table = pd.read_parquet(out / "results.parquet")
    assert (table["status"] == "done").all() and len(table) == 3
    assert sorted(table["damping_ratio"].round(3)) == [0.015, 0.025, 0.035]
    assert "3/3 done, 0 failed" in cap.err and "results.parquet" in cap.out
    assert (out / "summary_media.png").is_file()
    # a second run finds everything done and starts no cluster
    assert main(["sweep", str(spec), "--out", str(out)]) == 0
    assert "3 done before" in capsys.readouterr().err
    assert pd.read_csv(out / "results.csv")["resumed"].all()


@pytest.mark.parametrize("text, match", [
    ('kind = "damping"\nmedia = "decay*.csv"\nworkers = 3\n', "unknown key 'workers'"),
    ('kind = "damping"\nmedia = "decay*.csv"\n[grid]\nverify_cycles = []\n', "is empty"),
    ('kind = "damping"\nmedia = "decay*.csv"\n[base]\nverify_steps = 6.5\n', "must be an integer"),
    ('kind = "damping"\nmedia = ["decay0.csv", "gone.mp4"]\n', "media not found"),
    ('kind = "damping"\nmedia = "decay*.csv\n', "not a valid TOML"),
])
def test_bad_spec_one_line_before_any_task(spec, tmp_path, capsys, text, match):
    spec.write_text(text)
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and match in err[0] and "spec.toml" in err[0]
    assert not out.exists()


def test_unreachable_scheduler_fails_within_seconds(spec, tmp_path, capsys):
    t0 = time.perf_counter()
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out"),
                 "--scheduler", "tcp://127.0.0.1:9"]) == 2
    assert time.perf_counter() - t0 < 20
    err = capsys.readouterr().err.strip().splitlines()
    assert "tcp://127.0.0.1:9" in err[-1] and err[-1].startswith("matcal: error: cannot reach")
    assert not (tmp_path / "out").exists()


def test_out_is_a_file(spec, tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["sweep", str(spec), "--out", str(f), "--sequential"]) == 2
    assert "not a directory" in capsys.readouterr().err


@pytest.mark.slow
def test_ctrl_c_stops_the_workers_and_keeps_finished_tasks(spec, tmp_path):
    """SIGINT to the whole process group, as a terminal's Ctrl-C: exit 130, one line,
    finished task folders whole, no process of the sweep left."""
    import os
    import signal
    import subprocess
    import sys

    for i in range(3, 8):
        write_decay_trace(spec.parent / f"decay{i}.csv", zeta=0.01 + 0.005 * i, seed=i)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "matcal", "sweep", str(spec), "--out", str(out),
                             "--workers", "1"], stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    t0 = time.perf_counter()
    while not (out / "tasks").is_dir() and time.perf_counter() - t0 < 240 and proc.poll() is None:
        time.sleep(0.5)
    assert proc.poll() is None, "the sweep ended before it could be interrupted"
    os.killpg(proc.pid, signal.SIGINT)
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == 130 and err.strip().splitlines()[-1] == "matcal: interrupted"
    assert "Traceback" not in err
    finished = list((out / "tasks").iterdir())
    assert 1 <= len(finished) < 8
    assert all((d / "task.json").is_file() and (d / "calibration.json").is_file() for d in finished)
    assert len(pd.read_csv(out / "results.csv")) == len(finished)
    left = subprocess.run(["ps", "-o", "pid=,args=", "-g", str(proc.pid)], capture_output=True,
                          text=True).stdout
    deadline = time.perf_counter() + 20
    while left.strip() and time.perf_counter() < deadline:      # the workers go with the sweep
        time.sleep(0.5)
        left = subprocess.run(["ps", "-o", "pid=,args=", "-g", str(proc.pid)],
                              capture_output=True, text=True).stdout
    assert not left.strip(), left
