"""matcal.fsi — monolithic ALE fluid-structure interaction in scikit-fem.

Modules: :mod:`~matcal.fsi.meshing` (gmsh meshes), :mod:`~matcal.fsi.fluid`
(Taylor-Hood Navier-Stokes forms, steady solver, volume-integral forces),
:mod:`~matcal.fsi.ale` (mesh motion, quality guard), :mod:`~matcal.fsi.coupling`
(the monolithic time stepper), :mod:`~matcal.fsi.output` (VTK, PNG, MP4) and the
cases in :mod:`matcal.fsi.cases` (``turek_hron``, ``fin``). See docs/fsi.md.
Submodules are imported on use so that ``import matcal.fsi`` stays light.
"""

__all__ = ["meshing", "fluid", "ale", "coupling", "output", "cases"]
