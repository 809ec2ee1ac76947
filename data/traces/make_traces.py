"""Re-creates data/traces/ladisk_bar_accel.csv from the published accelerometer record.

Input: the ``time,signal`` export (m/s^2, 50 kHz, from 1 ms after the hammer's
force peak) of ``data/acceleration.lvm`` in ladisk/ImageBasedModalAnalysisTutorial
(MIT licence, LICENSE-ladisk here). Output: the first 0.5 s, decimated to
10 kHz with a polyphase anti-alias filter, 7 significant digits.

    python data/traces/make_traces.py SOURCE.csv [OUT.csv]
"""
import sys

import numpy as np
import pandas as pd
from scipy.signal import resample_poly

FACTOR, DURATION_S = 5, 0.5


def main(src: str, out: str = "ladisk_bar_accel.csv") -> None:
    d = pd.read_csv(src)
    t, x = d["time"].to_numpy(float), d["signal"].to_numpy(float)
    fs = 1.0 / float(np.median(np.diff(t)))
    y = resample_poly(x, 1, FACTOR)
    n = int(round(DURATION_S * fs / FACTOR))
    ts = np.arange(n) * FACTOR / fs
    with open(out, "w") as fh:
        fh.write("# free-free steel bar, accelerometer, hammer impact; "
                 "ladisk/ImageBasedModalAnalysisTutorial (MIT), see README.md\n")
        fh.write("t_s,accel_m_s2\n")
        for a, b in zip(ts, y[:n]):
            fh.write(f"{a:.5f},{b:.7g}\n")


if __name__ == "__main__":
    main(*sys.argv[1:])
