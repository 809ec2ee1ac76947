"""matcal.record.materials: the one record -> material/damping boundary."""
import copy

import pytest

from matcal.errors import InputError
from matcal.record import material_from_record, override_material, record_parameters
from matcal.solid.damping import KelvinVoigt, Maxwell, Rayleigh, from_parameters

from _records import decay_record, sag_record


def _maxwell_record():
    rec = copy.deepcopy(decay_record())
    rec["model"]["damping"] = "maxwell"
    for n in ("alpha", "beta"):
        del rec["parameters"][n]
    rec["parameters"]["G_1"] = {"value": 5.0e4, "unit": "Pa", "stderr": 1e3,
                                "ci95": [4.8e4, 5.2e4]}
    rec["parameters"]["tau_1"] = {"value": 0.01, "unit": "s", "stderr": 1e-3,
                                  "ci95": [0.008, 0.012]}
    return rec


def test_record_parameters_carry_units_stderr_and_ci95():
    q = record_parameters(decay_record())
    assert q["E"].unit == "Pa" and q["alpha"].unit == "1/s" and q["beta"].unit == "s"
    assert q["alpha"].ci95[0] <= q["alpha"].value <= q["alpha"].ci95[1]
    assert q["alpha"].stderr > 0


@pytest.mark.parametrize("rec, kind, check", [
    (decay_record(), Rayleigh, lambda d: (d.alpha, d.beta) == (0.2, 1.0e-3)),
    (_maxwell_record(), Maxwell, lambda d: d.branches == ((5.0e4 / 1.0e6, 0.01),)),
])
def test_damping_objects_from_records(rec, kind, check):
    m = material_from_record(rec)
    assert isinstance(m.damping_model, kind) and check(m.damping_model)
    E, nu, rho, damping = m                      # unpacks as before
    assert (E, nu, rho) == (1.0e6, 0.49, 1120.0) and damping["model"] == rec["model"]["damping"]


def test_sag_record_has_no_damping_and_its_law():
    m = material_from_record(sag_record())
    assert m.damping is None and m.damping_model is None and m.fsi_law in ("neo-hookean", "svk")


def test_from_parameters_is_the_one_conversion():
    assert from_parameters("kelvin-voigt", {"tau": 0.0064}) == KelvinVoigt(0.0064)
    assert from_parameters("rayleigh", {"beta": 1e-3}) == Rayleigh(0.0, 1e-3)
    assert from_parameters(None, {}) is None
    with pytest.raises(InputError, match="needs E"):
        from_parameters("maxwell", {"G_1": 1e4, "tau_1": 0.1})
    with pytest.raises(InputError, match="unknown damping model"):
        from_parameters("coulomb", {})


def test_override_material_keeps_a_valid_record():
    rec = decay_record()
    out = override_material(rec, E=2.0e6, nu=0.45, tau=0.005)
    m = material_from_record(out)
    assert (m.E, m.nu) == (2.0e6, 0.45) and m.damping_model == KelvinVoigt(0.005)
    assert m.parameters["E"].fixed and m.parameters["E"].stderr is None
    assert "alpha" not in out["parameters"]
    assert material_from_record(rec).E == 1.0e6   # the original is untouched
    kept = material_from_record(override_material(rec, alpha=0.5)).damping_model
    assert kept == Rayleigh(0.5, 1.0e-3)
    with pytest.raises(InputError, match="cannot override 'G'"):
        override_material(rec, G=1.0)
    with pytest.raises(InputError, match="poisson"):
        override_material(rec, nu=0.5)
