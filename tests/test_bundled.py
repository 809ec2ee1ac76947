"""Bundled files reach the package through importlib.resources, in a checkout and in a wheel."""
from __future__ import annotations

import fnmatch
import os
import subprocess
import sys
import zipfile

import pytest

from matcal.bundled import bundled_path, calibrations_dir, data_dir
from matcal.errors import InputError

from conftest import REPO

try:
    import tomllib
except ModuleNotFoundError:          # Python 3.10
    import tomli as tomllib

#: What `matcal demo`, the bell's default margin and the Quickstart read, relative to the package.
NEEDED = ["data/manifest.json", "data/moldstar30_sag.jpg", "data/moldstar30_decay95.mp4",
          "data/moldstar30_decay85.mp4", "data/specimens/moldstar30_sag.toml",
          "data/specimens/moldstar30_decay95.toml", "data/specimens/moldstar30_decay85.toml",
          "calibrations/ecoflex30/damping/calibration.json",
          "calibrations/ecoflex30/modulus/calibration.json",
          # the Quickstart's real trace travels with its licence and provenance
          "data/traces/ladisk_bar_accel.csv", "data/traces/LICENSE-ladisk",
          "data/traces/README.md"]


def test_bundled_folders_are_the_checkouts():
    assert data_dir().resolve() == (REPO / "data").resolve()
    assert calibrations_dir().resolve() == (REPO / "calibrations").resolve()


def test_demo_and_bell_defaults_resolve():
    from matcal.cli.demo import bundled_data_dir
    from matcal.fsi.cases.bell import default_margin_calibration
    assert bundled_data_dir() == data_dir()
    assert (bundled_data_dir() / "specimens" / "moldstar30_sag.toml").is_file()
    assert default_margin_calibration() == calibrations_dir() / "ecoflex30/damping/calibration.json"


def test_missing_bundled_file_is_one_line():
    with pytest.raises(InputError, match="matcal/data/no_such.mp4") as exc:
        bundled_path("data", "no_such.mp4")
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("rel", NEEDED)
def test_package_data_ships_what_the_commands_read(rel):
    """Each file the demo / bell defaults read exists and is matched by a package-data glob."""
    globs = tomllib.loads((REPO / "pyproject.toml").read_text())[
        "tool"]["setuptools"]["package-data"]["matcal"]
    assert bundled_path(*rel.split("/")).is_file()
    assert any(fnmatch.fnmatch(rel, g) and rel.count("/") == g.count("/") for g in globs)


@pytest.mark.slow
def test_wheel_install_runs_the_demo(tmp_path):
    """`pip wheel .`, install it (no editable link, no checkout on the path) and run the demo
    from a directory outside the checkout."""
    py = sys.executable
    wheels, target, cwd = tmp_path / "wheels", tmp_path / "site", tmp_path / "user"
    cwd.mkdir()
    subprocess.run([py, "-m", "pip", "wheel", str(REPO), "-w", str(wheels), "--no-deps", "-q"],
                   check=True, cwd=tmp_path)
    whl, = wheels.glob("matcal-*.whl")
    names = zipfile.ZipFile(whl).namelist()
    assert all(f"matcal/{rel}" in names for rel in NEEDED)
    subprocess.run([py, "-m", "pip", "install", "--no-deps", "--no-compile", "-q", "--target",
                    str(target), str(whl)], check=True)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(PYTHONPATH=str(target), MPLBACKEND="Agg")
    where = subprocess.run([py, "-c", "import matcal; print(matcal.__file__)"], env=env,
                           cwd=cwd, capture_output=True, text=True, check=True).stdout
    assert where.startswith(str(target))
    run = subprocess.run([py, "-m", "matcal", "demo", "--out", "out/demo"], env=env, cwd=cwd,
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert "demo finished" in run.stdout
    assert (cwd / "out/demo/moldstar30-damping/calibration.json").is_file()
