import subprocess
import sys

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
