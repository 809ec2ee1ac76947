import subprocess
import sys

import pytest

from matcal.cli import main


def test_help_lists_and_exits_zero(capsys):
    try:
        main(["--help"])
    except SystemExit as exc:
        assert exc.code == 0
    assert "matcal" in capsys.readouterr().out


def test_unknown_command_is_one_line():
    r = subprocess.run([sys.executable, "-m", "matcal", "no-such-command"],
                       capture_output=True, text=True)
    assert r.returncode != 0
    assert "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


# ---------------------------------------------------------------- output paths, before any work
def _commands(tmp_path):
    """Every command with an output option, its output pointed at ``{out}``."""
    from conftest import DATA, REPO
    sp, cal = DATA / "specimens", REPO / "calibrations/moldstar30"
    return {
        "fit-modulus": ["fit-modulus", str(DATA / "moldstar30_sag.jpg"), "--specimen",
                        str(sp / "moldstar30_sag.toml"), "--out", "{out}"],
        "fit-damping": ["fit-damping", str(DATA / "moldstar30_decay95.mp4"), "--specimen",
                        str(sp / "moldstar30_decay95.toml"), "--E", "1e6", "--out", "{out}"],
        "fsi fin": ["fsi", "fin", "--calibration", str(cal / "damping/calibration.json"),
                    "--out", "{out}"],
        "fsi bell": ["fsi", "bell", "--calibration", str(cal / "damping/calibration.json"),
                     "--out", "{out}"],
        "demo": ["demo", "--out", "{out}"],
        "report": ["report", str(cal / "modulus/calibration.json"), "--out", "{out}"],
        "sweep": ["sweep", str(tmp_path / "spec.toml"), "--out", "{out}"],
    }, {
        "synth": ["synth", "sag", str(sp / "moldstar30_sag.toml"), "--E", "1e6", "--out", "{out}"],
        "simulate static": ["simulate", "static", str(sp / "moldstar30_sag.toml"), "--E", "1e6",
                            "--json", "{out}"],
        "simulate modal": ["simulate", "modal", str(sp / "moldstar30_sag.toml"), "--E", "1e6",
                           "--json", "{out}"],
        "plan": ["plan", str(sp / "moldstar30_sag.toml"), "--E-guess", "1e6", "--json", "{out}"],
    }


DIR_COMMANDS = ["fit-modulus", "fit-damping", "fsi fin", "fsi bell", "demo", "report", "sweep"]
FILE_COMMANDS = ["synth", "simulate static", "simulate modal", "plan"]


def _run_refused(tmp_path, capsys, monkeypatch, argv, out):
    """main() on argv with {out} -> out: exit 2, one line, and the command itself never ran."""
    import argparse
    ran = []
    real = argparse.ArgumentParser.parse_args

    def parse(self, *a, **k):                 # swap each command's func for a recorder
        ns = real(self, *a, **k)
        if getattr(ns, "func", None) is not None:
            ns.func = lambda args: ran.append(args) or 0
        return ns

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", parse)
    code = main([out if a == "{out}" else a for a in argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and not ran, err
    return err[0]


@pytest.mark.parametrize("name", DIR_COMMANDS)
@pytest.mark.parametrize("where, word", [("afile", "exists and is not a directory"),
                                         ("afile/sub", "afile is a file")])
def test_out_directory_in_the_way_is_one_line_before_work(tmp_path, capsys, monkeypatch, name,
                                                          where, word):
    (tmp_path / "afile").write_text("x")
    argv = _commands(tmp_path)[0][name]
    line = _run_refused(tmp_path, capsys, monkeypatch, argv, str(tmp_path / where))
    assert line.startswith("matcal: error: --out ") and word in line


@pytest.mark.parametrize("name", FILE_COMMANDS)
def test_output_file_in_the_way_is_one_line_before_work(tmp_path, capsys, monkeypatch, name):
    (tmp_path / "afile").write_text("x")
    argv = _commands(tmp_path)[1][name]
    target = "x.png" if name == "synth" else "x.json"
    line = _run_refused(tmp_path, capsys, monkeypatch, argv, str(tmp_path / "afile" / target))
    assert "afile is a file" in line
    if name != "synth":                       # synth: a name without suffix is a frames folder
        (tmp_path / "adir").mkdir()
        line = _run_refused(tmp_path, capsys, monkeypatch, argv, str(tmp_path / "adir"))
        assert "is a directory; give a file name" in line


def test_out_directory_check_does_not_refuse_good_paths(tmp_path, monkeypatch, capsys):
    """The same commands with a fresh --out reach the command (the recorder runs)."""
    import argparse
    ran = []
    real = argparse.ArgumentParser.parse_args

    def parse(self, *a, **k):
        ns = real(self, *a, **k)
        if getattr(ns, "func", None) is not None:
            ns.func = lambda args: ran.append(args.command) or 0
        return ns

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", parse)
    dirs, files = _commands(tmp_path)
    for name, argv in {**dirs, **files}.items():
        out = str(tmp_path / "new" / ("x.json" if name in files else name.replace(" ", "-")))
        assert main([out if a == "{out}" else a for a in argv]) == 0, capsys.readouterr().err
    assert len(ran) == len(dirs) + len(files)


@pytest.mark.parametrize("band", [["--band", "-5:100"], ["--band=-5:100"], ["--band", "-.5:9"]])
def test_negative_band_edge_is_one_clear_line(tmp_path, capsys, band):
    """Not argparse's 'expected one argument': the band's own check names the problem."""
    code = main(["fit-damping", str(tmp_path / "trace.csv"), *band, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "need 0 < LO < HI (Hz)" in err[0]
    assert band[-1].split("=")[-1] in err[0]


def test_join_dash_values_only_joins_the_listed_options():
    from matcal.cli import join_dash_values
    assert join_dash_values(["fit-damping", "t.csv", "--band", "-5:100", "--E", "-3"]) == \
        ["fit-damping", "t.csv", "--band=-5:100", "--E", "-3"]
    assert join_dash_values(["--band", "--force"]) == ["--band", "--force"]   # not a value
    assert join_dash_values(["--band"]) == ["--band"]
