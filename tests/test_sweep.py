"""matcal.sweep: spec checks, task keys, the Dask engine, resume, isolated failures."""
import json
import shutil
import time

import pandas as pd
import pytest

from matcal.errors import InputError
from matcal.sweep import execute_task, load_spec, open_client, parse_spec, run_sweep

from conftest import DATA, SPECIMENS, write_decay_trace

ZETAS = (0.01, 0.02, 0.03, 0.04)


@pytest.fixture
def traces(tmp_path):
    """Four decay traces of known damping ratio + one flat trace (not a decay) + a spec."""
    d = tmp_path / "traces"
    d.mkdir()
    for i, z in enumerate(ZETAS):
        write_decay_trace(d / f"decay{i}.csv", zeta=z, seed=i)
    (d / "flat.csv").write_text("t_s,x_mm\n" + "\n".join(f"{i / 200:.4f},0.0" for i in range(800)))
    (d / "spec.toml").write_text('kind = "damping"\nmedia = "decay*.csv"\n[base]\ndiagnose = false\n')
    return d


def _spec(d, media='"decay*.csv"'):
    (d / "s.toml").write_text(f'kind = "damping"\nmedia = {media}\n[base]\ndiagnose = false\n')
    return load_spec(d / "s.toml")


@pytest.fixture(scope="module")
def client():
    """Two single-threaded workers in this process (process workers: test_cli_sweep)."""
    c, cluster = open_client(workers=2, processes=False)
    yield c
    c.close()
    cluster.close()


# ----------------------------------------------------------------- spec
def test_spec_expands_media_and_grid(traces):
    data = {"kind": "damping", "media": "decay*.csv", "base": {"diagnose": False},
            "grid": {"verify_cycles": [0.0, 5.0]}}
    spec = parse_spec(data, base_dir=traces)
    assert len(spec.tasks) == 8 and spec.swept == ("verify_cycles", "media")
    assert len({t.key for t in spec.tasks}) == 8
    assert spec.tasks[0].shown["media"] == "decay0.csv"      # as written, relative to the spec


def test_task_key_follows_the_file_content(traces):
    before = _spec(traces).tasks[0].key
    assert _spec(traces).tasks[0].key == before               # same inputs, same key
    write_decay_trace(traces / "decay0.csv", zeta=0.05)
    assert _spec(traces).tasks[0].key != before


@pytest.mark.parametrize("data, match", [
    ({"kind": "damping", "media": "decay*.csv", "colour": 1}, "unknown key 'colour'"),
    ({"kind": "damping", "media": "decay*.csv", "base": {"zeta": 1}}, "unknown damping parameter"),
    ({"kind": "damping", "media": "decay*.csv", "grid": {"verify_cycles": []}}, "is empty"),
    ({"kind": "damping", "media": "decay*.csv", "grid": {"verify_cycles": 5.0}}, "must be a list"),
    ({"kind": "damping", "media": "decay*.csv", "base": {"verify_cycles": "five"}},
     "verify_cycles must be a number"),
    ({"kind": "damping", "media": "decay*.csv", "base": {"diagnose": 1}}, "true or false"),
    ({"kind": "damping", "media": "missing.mp4"}, "media not found"),
    ({"kind": "damping", "media": "*.mp4"}, "matches no file"),
    ({"kind": "damping"}, "needs media"),
    ({"kind": "sailing"}, "kind must be one of"),
    ({"kind": "modulus", "media": "decay0.csv", "specimen": "nope.toml"}, "specimen file not found"),
    ({"kind": "fin", "base": {"calibration": "nope.json"}}, "calibration record not found"),
    ({"kind": "fin"}, "needs 'calibration'"),
    ({"kind": "bell", "base": {"calibration": "nope.json", "period_s": "slow"}},
     "period_s must be a number"),
])
def test_bad_spec_is_one_input_error(traces, data, match):
    with pytest.raises(InputError, match=match):
        parse_spec(data, base_dir=traces)


def test_fsi_spec_checks_records_and_gait(tmp_path):
    cal = DATA.parent / "calibrations" / "moldstar30" / "damping" / "calibration.json"
    spec = parse_spec({"kind": "fin", "base": {"calibration": str(cal), "cycles": 0.5},
                       "grid": {"period_s": [1.0, 1.25], "E": [0.8e6, 1.2e6]}})
    assert len(spec.tasks) == 4 and set(spec.swept) == {"period_s", "E"}
    with pytest.raises(InputError, match="gait"):
        parse_spec({"kind": "bell", "base": {"calibration": str(cal), "coast_s": -1.0}})
    with pytest.raises(InputError, match="poisson"):
        parse_spec({"kind": "fin", "base": {"calibration": str(cal), "nu": 0.5}})


# ----------------------------------------------------------------- engine
def _figures(table):
    cols = ["task", "status", "period_s", "damping_ratio", "damping_ratio_stderr"]
    return table[cols].sort_values("task").reset_index(drop=True)


def test_dask_sweep_matches_the_sequential_path(traces, tmp_path, client):
    spec = _spec(traces)
    seq = run_sweep(spec, tmp_path / "seq", sequential=True)
    par = run_sweep(spec, tmp_path / "dask", client=client)
    assert (par.table["status"] == "done").all() and len(par.table) == 4
    pd.testing.assert_frame_equal(_figures(seq.table), _figures(par.table))
    for z, got in zip(ZETAS, par.table["damping_ratio"]):
        assert got == pytest.approx(z, rel=0.03)
    for name in par.table["task"]:
        rec = json.loads((tmp_path / "dask" / "tasks" / name / "calibration.json").read_text())
        assert rec["measurement"]["damping_ratio"] > 0
    back = pd.read_parquet(tmp_path / "dask" / "results.parquet")
    pd.testing.assert_frame_equal(_figures(back), _figures(par.table))
    assert len(pd.read_csv(tmp_path / "dask" / "results.csv")) == 4
    assert [p.name for p in par.figures] == ["summary_media.png"]


def test_failing_task_is_isolated(traces, tmp_path, client):
    spec = _spec(traces, media='["decay0.csv", "flat.csv", "decay1.csv"]')
    res = run_sweep(spec, tmp_path / "out", client=client)
    t = res.table.set_index("media")
    assert res.n_failed == 1 and t.loc["flat.csv", "status"] == "failed"
    assert "not a decay" in t.loc["flat.csv", "error"]
    assert (t.loc[["decay0.csv", "decay1.csv"], "status"] == "done").all()
    assert not (tmp_path / "out" / "tasks" / t.loc["flat.csv", "task"]).exists()
    assert (tmp_path / "out" / "failed" / t.loc["flat.csv", "task"] / "task.json").is_file()


def test_killed_sweep_resumes(traces, tmp_path, client):
    """A kill after two tasks: their folders + a half-written staging folder; the re-run
    runs only the other two and gives the table of an uninterrupted run."""
    out = tmp_path / "out"
    spec = _spec(traces)
    for task in spec.tasks[:2]:
        assert execute_task(task, str(out))["status"] == "done"
    stamp = {t.name: (out / "tasks" / t.name / "task.json").stat().st_mtime_ns
             for t in spec.tasks[:2]}
    junk = out / ".staging" / f"{spec.tasks[2].name}.killed"
    junk.mkdir(parents=True)
    (junk / "tip.csv").write_text("t_s,x_mm\n0.0,1")
    res = run_sweep(spec, out, client=client)
    assert list(res.table["resumed"]) == [True, True, False, False]
    assert all((out / "tasks" / n / "task.json").stat().st_mtime_ns == m for n, m in stamp.items())
    assert not (out / ".staging").exists()
    fresh = run_sweep(spec, tmp_path / "fresh", sequential=True)
    pd.testing.assert_frame_equal(_figures(fresh.table), _figures(res.table))


def test_interrupt_keeps_finished_outputs(traces, tmp_path, client):
    out = tmp_path / "out"
    spec = _spec(traces)

    def stop_after_one(p):
        if p.done >= 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, out, client=client, progress=stop_after_one)
    table = pd.read_csv(out / "results.csv")
    assert (table["status"] == "done").all() and len(table) >= 1
    # the test's own client is not closed by the sweep: a task it was running may
    # still finish (into tasks/) -- wait for it, then nothing in tasks/ is partial
    t0 = time.monotonic()
    while any(client.processing().values()) and time.monotonic() - t0 < 60:
        time.sleep(0.05)
    done = [d for d in (out / "tasks").iterdir()]
    assert done and all((d / "task.json").is_file() and (d / "calibration.json").is_file()
                        for d in done)
    res = run_sweep(spec, out, sequential=True)                # and the rest resumes
    assert (res.table["status"] == "done").all() and res.table["resumed"].sum() == len(done)
    assert not (out / ".staging").exists()


@pytest.mark.slow
def test_modulus_batch_two_specimen_variants(tmp_path, client):
    """E of the bundled sag photo with the true and a 5 % thicker specimen.

    Same sag, self-weight load ~ rho h, bending stiffness ~ E h^3: E ~ 1/h^2.
    """
    thick = tmp_path / "thick.toml"
    thick.write_text((SPECIMENS / "moldstar30_sag.toml").read_text()
                     .replace("thickness_mm = 2.1", "thickness_mm = 2.205"))
    spec = parse_spec({"kind": "modulus", "media": str(DATA / "moldstar30_sag.jpg"),
                       "base": {"diagnose": False},
                       "grid": {"specimen": [str(SPECIMENS / "moldstar30_sag.toml"), str(thick)]},
                       "plot": {"x": "thickness_mm"}})
    res = run_sweep(spec, tmp_path / "out", client=client)
    t = res.table.set_index("thickness_mm")
    assert (t["status"] == "done").all()
    truth = json.loads((DATA / "manifest.json").read_text())["moldstar30_sag.jpg"]["E_Pa"]
    assert t.loc[2.1, "E_ci95_lo"] < truth < t.loc[2.1, "E_ci95_hi"]
    assert t.loc[2.205, "E"] / t.loc[2.1, "E"] == pytest.approx(1.05 ** -2, rel=0.01)
    assert {p.name for p in res.figures} == {"summary_specimen.png", "summary_thickness_mm.png"}


@pytest.mark.slow   # two coarse fin runs of 2 steps each (~1-3 min)
def test_fin_sweep_runs_the_fsi_case_with_material_overrides(tmp_path):
    from matcal.record import material_from_record

    cal = DATA.parent / "calibrations" / "moldstar30" / "damping" / "calibration.json"
    spec = parse_spec({"kind": "fin", "base": {"calibration": str(cal), "cycles": 0.02},
                       "grid": {"E": [0.8e6, 1.2e6]}})
    res = run_sweep(spec, tmp_path / "out", sequential=True)
    assert (res.table["status"] == "done").all() and list(res.table["n_steps"]) == [2, 2]
    for _, row in res.table.iterrows():
        d = tmp_path / "out" / row["out"]
        assert material_from_record(json.loads((d / "calibration.json").read_text())).E == row["E"]
        assert len((d / "tip.csv").read_text().splitlines()) == 3       # header + 2 steps
    assert [p.name for p in res.figures] == ["summary_E.png"]
