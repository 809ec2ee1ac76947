"""State transfer onto another mesh of the same domain (Turek-Hron FSI3, coarse, a few steps)."""
import numpy as np
import pytest

from matcal.errors import InputError
from matcal.fsi.cases import turek_hron as th
from matcal.fsi.refine import fluid_integrals, transfer_state

KW = dict(dt=0.05, theta=1.0, h_fluid=0.08)


@pytest.fixture(scope="module")
def fsi3_early(tmp_path_factory):
    """FSI3 on a coarse mesh after 4 steps of the inflow ramp, and its checkpoint."""
    fsi, tm = th.setup("FSI3", h_solid=0.02, **KW)
    for _ in range(4):
        fsi.step()
    ck = tmp_path_factory.mktemp("refine") / "coarse.npz"
    th.save_checkpoint(fsi, ck)
    return fsi, tm, ck


def _one_step_force(fsi):
    fsi.step()
    return fsi.force(["cylinder", "interface"])


def test_transfer_onto_the_same_mesh_reproduces_the_state(fsi3_early):
    """Same mesh: u exact, v and p to the straight-sided lookup (1e-5), the next step's force to 1e-5 of |F|."""
    old, _, ck = fsi3_early
    new, _ = th.setup("FSI3", h_solid=0.02, **KW)
    state, rep = transfer_state(old, new)
    np.testing.assert_allclose(state["u"], old.u, atol=1e-12)
    assert np.abs(state["v"] - old.v).max() < 1e-5 * np.abs(old.v).max()
    assert np.abs(state["p"] - old.p).max() < 1e-5 * np.abs(old.p).max()
    assert rep.mass_error < 1e-12 and rep.kinetic_error < 1e-6
    new.restore(state)
    ref, _ = th.setup("FSI3", h_solid=0.02, **KW)
    with np.load(ck) as z:
        ref.restore({k: z[k] for k in z.files})
    f_new, f_ref = _one_step_force(new), _one_step_force(ref)
    np.testing.assert_allclose(f_new, f_ref, rtol=0, atol=1e-5 * np.hypot(*f_ref))


def test_transfer_onto_a_finer_mesh_keeps_mass_flag_and_force(fsi3_early, tmp_path):
    """h_solid 0.02 -> 0.014: fluid mass to 1e-3 (the polygon of the cylinder), kinetic energy to 1 %,
    point A exactly, the next step's drag within 2 % of the coarse mesh's (same state), and the
    written checkpoint continues with ``run(resume=True)`` on the new mesh."""
    old, tm, ck = fsi3_early
    dst = tmp_path / "fine.npz"
    rep, tips = th.transfer_checkpoint("FSI3", ck, dst, dict(h_solid=0.02, **KW), dict(h_solid=0.014, **KW))
    assert rep.dofs_after > 1.3 * rep.dofs_before
    assert rep.mass_error < 1e-3 and rep.kinetic_error < 1e-2 and rep.momentum_error < 1e-2
    np.testing.assert_allclose(tips[1], tips[0], rtol=1e-9)
    np.testing.assert_allclose(tips[0], old.displacement_at(tm.points["A"]), rtol=1e-12)
    ts = th.run("FSI3", t_end=old.t + KW["dt"], checkpoint=dst, resume=True, h_solid=0.014, **KW)
    coarse, _ = th.setup("FSI3", h_solid=0.02, **KW)
    with np.load(ck) as z:
        coarse.restore({k: z[k] for k in z.files})
    f_coarse = _one_step_force(coarse)
    assert ts.t[0] == pytest.approx(old.t + KW["dt"]) and len(ts.t) == 1
    assert ts.force[0, 0] == pytest.approx(f_coarse[0], rel=0.02)
    with pytest.raises(InputError, match="exists"):
        th.transfer_checkpoint("FSI3", ck, dst, dict(h_solid=0.02, **KW), dict(h_solid=0.014, **KW))


def test_fluid_integrals_of_a_uniform_flow():
    """Uniform flow (1, -2) m/s on the undeformed channel: mass = rho * area, momentum = mass * v."""
    fsi, tm = th.setup("FSI3", h_solid=0.03, dt=0.05, theta=1.0, h_fluid=0.1)
    v = np.zeros(fsi.nv)
    v[0::2], v[1::2] = 1.0, -2.0
    m, q, k = fluid_integrals(fsi.bvf, np.zeros(fsi.nv), v, 1000.0)
    area = 2.5 * 0.41 - np.pi * 0.05 ** 2 - 0.35 * 0.02  # flag inside the fluid polygon's hole, up to the arc
    assert m == pytest.approx(1000.0 * area, rel=2e-3)
    np.testing.assert_allclose(q, m * np.array([1.0, -2.0]), rtol=1e-12)
    assert k == pytest.approx(0.5 * m * 5.0, rel=1e-12)
