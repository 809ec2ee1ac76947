"""matcal.fsi.runner: the time loop and CSV writers the fin and bell cases share."""
from dataclasses import dataclass

import pytest

from matcal.errors import ConvergenceError
from matcal.fsi.runner import CsvSeries, run_steps


@dataclass(frozen=True)
class _Info:
    t: float
    step: int = 0
    n_steps: int = 0


class _FakeFSI:
    """Steps of 0.1 s; step number ``fail_at`` raises like a non-converged Newton solve."""

    def __init__(self, fail_at=None):
        self.t, self.k, self.fail_at = 0.0, 0, fail_at

    def step(self):
        from matcal.errors import MatcalError
        self.k += 1
        if self.k == self.fail_at:
            raise MatcalError("Newton did not converge")
        self.t = round(self.t + 0.1, 10)
        return _Info(self.t)


@pytest.mark.parametrize("n_steps, every, frames", [(6, 2, [0, 1, 2, 3]), (5, 10, [0])])
def test_run_steps_observes_each_step_and_writes_frames(tmp_path, n_steps, every, frames):
    seen, written, told = [], [], []
    run_steps(_FakeFSI(), n_steps, every, tmp_path, lambda info: (seen.append(info.t) or info.t,),
              lambda fsi, k: written.append(k), lambda info, t: told.append((info.step, info.n_steps, t)))
    assert seen == pytest.approx([0.1 * (i + 1) for i in range(n_steps)])
    assert written == frames
    assert told[-1] == (n_steps, n_steps, pytest.approx(0.1 * n_steps))


def test_failed_step_names_the_time_and_the_folder(tmp_path):
    with pytest.raises(ConvergenceError, match=r"Newton did not converge; outputs up to t = 0.2000 s"):
        run_steps(_FakeFSI(fail_at=3), 10, 1, tmp_path, lambda info: (), lambda fsi, k: None)


def test_csv_series_rows_are_on_disk_before_close(tmp_path):
    cs = CsvSeries(tmp_path, {"a.csv": ["t_s", "x_mm"], "b.csv": ["t_s"]})
    cs.row("a.csv", ["0.1", "2.5"])
    assert (tmp_path / "a.csv").read_text().splitlines() == ["t_s,x_mm", "0.1,2.5"]
    cs.close()
    assert (tmp_path / "b.csv").read_text().strip() == "t_s"
