"""gmsh-generated meshes: tags, subdomains, named points."""
import numpy as np
import pytest

from matcal.fsi import meshing


def _areas(m):
    p, t = m.p, m.t
    return 0.5 * ((p[0, t[1]] - p[0, t[0]]) * (p[1, t[2]] - p[1, t[0]])
                  - (p[0, t[2]] - p[0, t[0]]) * (p[1, t[1]] - p[1, t[0]]))


@pytest.mark.parametrize("make, area, names", [
    (lambda: meshing.dfg_channel(0.02, 0.06), 2.2 * 0.41 - np.pi * 0.05 ** 2,
     {"inlet", "outlet", "walls", "cylinder"}),
    (lambda: meshing.turek_hron(0.01, 0.06), 2.5 * 0.41 - np.pi * 0.05 ** 2,
     {"inlet", "outlet", "walls", "cylinder", "interface", "clamp"}),
    (lambda: meshing.fin_tank(h_fin=0.002, h_far=0.03), 0.42 * 0.32 - 0.02 * 0.006,
     {"walls", "open", "connector", "interface", "clamp"}),
])
def test_mesh_area_and_tags(make, area, names):
    tm = make()
    a = np.abs(_areas(tm.mesh))
    assert a.min() > 0
    assert a.sum() == pytest.approx(area, rel=2e-3)  # polygonal cylinder
    assert names <= set(tm.mesh.boundaries)
    assert all(len(tm.mesh.boundaries[n]) > 0 for n in names)


def test_turek_hron_flag_and_point_A():
    tm = meshing.turek_hron(0.01, 0.06)
    m = tm.mesh
    flag = np.abs(_areas(m))[m.subdomains["solid"]].sum()
    x0 = 0.2 + np.sqrt(0.05 ** 2 - 0.01 ** 2)           # where the flag leaves the cylinder
    a = np.arcsin(0.01 / 0.05)
    segment = 0.05 ** 2 * (a - np.sin(a) * np.cos(a))   # circular segment beyond the chord x = x0
    assert flag == pytest.approx(0.02 * (0.6 - x0) - segment, rel=1e-3)
    np.testing.assert_allclose(m.p[:, tm.points["A"]], [0.6, 0.2], atol=1e-12)
    # interface facets are shared by one fluid and one solid element
    f2t = m.f2t[:, m.boundaries["interface"]]
    assert (f2t >= 0).all()
    solid = np.zeros(m.nelements, bool)
    solid[m.subdomains["solid"]] = True
    assert (solid[f2t[0]] != solid[f2t[1]]).all()
