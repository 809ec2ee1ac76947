"""Small synthetic calibration records for the record/report tests.

Every array is computed from known parameters (a heavy-elastica-like curve,
a damped sinusoid with known zeta), so the report tests can check that the
numbers they print are the numbers that went in.
"""
from __future__ import annotations

import numpy as np

from conftest import make_specimen
from matcal.record import build_record, camera_block

__all__ = ["sag_record", "decay_record", "measurement_only_record", "diagnosed_sag_record",
           "diagnosed_decay_record",
           "synthetic_frame", "SAG_E", "DECAY_PERIOD", "DECAY_ZETA"]

SAG_E = 1.0e6
DECAY_PERIOD = 0.4212
DECAY_ZETA = 0.0139


def _sag_curves(n=200, droop=0.9, L=88.3):
    """A drooping curve of free length L: tangent angle theta(s) = -droop*pi/2*(2s/L - (s/L)^2)."""
    s = np.linspace(0.0, L, n)
    th = -droop * np.pi / 2 * (2 * s / L - (s / L) ** 2)
    ds = np.diff(s, prepend=0.0)
    x = np.cumsum(np.cos(th) * ds)
    y = np.cumsum(np.sin(th) * ds)
    return s, np.column_stack([x, y])


def _camera():
    """Lab mm -> px: 10 px/mm, origin at px (200, 150), y up -> image rows down."""
    H = np.array([[10.0, 0.0, 200.0], [0.0, -10.0, 150.0], [0.0, 0.0, 1.0]])
    return camera_block(H, image_size_px=(1280, 1000),
                        distortion={"center_px": [640.0, 500.0], "k1": -0.01, "k2": 0.0,
                                    "norm_px": 640.0})


def synthetic_frame(width=1280, height=1000):
    """A BGR uint8 'video frame': white paper with 1 mm (10 px) grey lines."""
    img = np.full((height, width, 3), 250, np.uint8)
    img[:, ::10] = (200, 215, 200)
    img[::10, :] = (200, 215, 200)
    img[:, ::100] = (90, 150, 90)
    img[::100, :] = (90, 150, 90)
    img[100:200, 120:200] = (40, 40, 40)  # clamp block
    return img


def sag_record(tmp_path=None, inputs=(), seed=0, **kw):
    rng = np.random.default_rng(seed)
    s, model = _sag_curves()
    measured = model + rng.normal(0.0, 0.03, model.shape)
    resid = rng.normal(0.0, 0.03, len(s))
    series = {"s_mm": s, "measured_centerline_mm": measured, "model_centerline_mm": model,
              "residual_mm": resid, "noise_mm": 0.03}
    series.update(kw.pop("series", {}))
    args = dict(
        specimen=make_specimen("sag"), test="sag",
        model={"kinematics": "large-deformation", "plane": "strain", "material": "neo-hookean",
               "damping": None, "effects": []},
        parameters={"E": {"value": SAG_E, "unit": "Pa", "stderr": 1.2e4,
                          "ci95": [SAG_E - 2.4e4, SAG_E + 2.4e4],
                          "budget": {"thickness": 0.78, "statistical": 0.12,
                                     "grid_scale": 0.07, "density": 0.03},
                          "sensitivity": 0.93}},
        fit={"residual_rms_mm": float(np.sqrt(np.mean(resid ** 2))), "n_points": len(s),
             "noise_mm": 0.03, "warnings": []},
        measurement={"scale_mm_per_px": 0.1, "period_s": None, "damping_ratio": None},
        diagnosis=None, inputs=inputs, command="matcal fit-modulus sag.png --specimen s.toml",
        series=series, extras={"camera": _camera(), "frame_image": None})
    args.update(kw)
    return build_record(**args)


def diagnosed_sag_record(inputs=(), seed=0):
    rng = np.random.default_rng(seed)
    s, model = _sag_curves()
    _, before = _sag_curves(droop=0.95)
    resid_before = 0.41 * np.sqrt(2) * np.sin(np.pi * s / s[-1]) + rng.normal(0, 0.03, len(s))
    diag = {"effects": [{"name": "parallax", "value": 1.021, "unit": "1", "stderr": 0.002,
                         "delta_bic": -310.5}],
            "before": {"residual_rms_mm": 0.41, "parameters": {"E": 0.93e6}},
            "after": {"residual_rms_mm": 0.04, "parameters": {"E": 1.0e6}},
            "unexplained_structure": False}
    return sag_record(inputs=inputs, seed=seed, diagnosis=diag,
                      model={"kinematics": "large-deformation", "plane": "strain",
                             "material": "neo-hookean", "damping": None,
                             "effects": ["parallax"]},
                      series={"before_model_centerline_mm": before,
                              "before_residual_mm": resid_before})


def _decay_series(seed=0, n=480, fps=60.0, x0=11.5):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fps
    w = 2 * np.pi / DECAY_PERIOD / np.sqrt(1 - DECAY_ZETA ** 2)  # undamped omega
    wd = w * np.sqrt(1 - DECAY_ZETA ** 2)
    fitx = x0 * np.exp(-DECAY_ZETA * w * t) * np.cos(wd * t)
    trace = fitx + rng.normal(0, 0.05, n)
    k = np.arange(int(t[-1] / DECAY_PERIOD))
    amp = x0 * np.exp(-DECAY_ZETA * w * k * DECAY_PERIOD)
    backbone = {"amplitude": amp, "frequency_hz": np.full(len(k), 1 / DECAY_PERIOD),
                "damping_ratio": np.full(len(k), DECAY_ZETA)}
    series = {"t_s": t, "trace": trace, "trace_fit": fitx, "trace_unit": "mm",
              "envelope": {"x0": x0, "zeta": DECAY_ZETA, "omega_rad_s": w, "t0_s": 0.0,
                           "offset": 0.0},
              "cycle_amplitude": amp,
              "log_decrement": np.full(len(k), 2 * np.pi * DECAY_ZETA / np.sqrt(1 - DECAY_ZETA ** 2))}
    return series, backbone


def decay_record(inputs=(), seed=0, **kw):
    series, backbone = _decay_series(seed)
    args = dict(
        specimen=make_specimen("decay"), test="decay",
        model={"kinematics": "large-deformation", "plane": "strain", "material": "neo-hookean",
               "damping": "rayleigh", "effects": []},
        parameters={"E": 1.0e6,
                    "alpha": {"value": 0.2, "unit": "1/s", "stderr": 0.01},
                    "beta": {"value": 1.0e-3, "unit": "s", "stderr": 5e-5}},
        fit={"residual_rms_mm": 0.05, "n_points": len(series["t_s"])},
        measurement={"scale_mm_per_px": 0.1, "period_s": DECAY_PERIOD,
                     "damping_ratio": DECAY_ZETA, "backbone": backbone},
        inputs=inputs, command="matcal fit-damping decay.mp4 --specimen d.toml",
        series=series)
    args.update(kw)
    return build_record(**args)


def measurement_only_record(inputs=(), seed=0):
    series, backbone = _decay_series(seed)
    series["trace_unit"] = "m/s^2"
    return build_record(
        None, "decay", model={}, parameters={},
        fit={"residual_rms_mm": None, "n_points": len(series["t_s"]), "residual_rms": 0.05,
             "residual_unit": "m/s^2"},
        measurement={"period_s": DECAY_PERIOD, "damping_ratio": DECAY_ZETA,
                     "backbone": backbone},
        inputs=inputs, command="matcal fit-damping lms_decay.csv --band 143.9:163.9",
        series=series)


def diagnosed_decay_record(inputs=(), seed=0):
    """Decay with amplitude-dependent damping: the naive fit is a constant-zeta sinusoid."""
    series, backbone = _decay_series(seed)
    t = np.asarray(series["t_s"])
    w = series["envelope"]["omega_rad_s"]
    naive = 11.5 * np.exp(-0.017 * w * t) * np.cos(w * np.sqrt(1 - 0.017 ** 2) * t)
    series["before_trace_fit"] = naive
    diag = {"effects": [{"name": "air_drag", "value": 0.021, "unit": "1/mm", "stderr": 0.002,
                         "delta_bic": -45.2}],
            "before": {"residual_rms_mm": float(np.sqrt(np.mean((series["trace"] - naive) ** 2))),
                       "parameters": {"alpha": 0.25}},
            "after": {"residual_rms_mm": 0.05, "parameters": {"alpha": 0.2}},
            "unexplained_structure": False}
    return decay_record(inputs=inputs, seed=seed, diagnosis=diag, series=series)
