"""Parametric gmsh builders of the specimens of the paper's numerical examples (Sec. 4).

One module per specimen, each with a ``build(comm, h_min=..., h_max=..., **dimensions)``
returning a :class:`Specimen` (distributed dolfinx mesh, facet tags, physical-group name ->
tag mapping, the geometry dataclass used, thickness 6.5 mm):

* :mod:`meshes.plate_hole`: quarter of a square plate with a central hole (Fig. 9);
* :mod:`meshes.single_edge_crack`: single-edge cracked specimen with two pin holes (Fig. 13);
* :mod:`meshes.double_edge_crack`: double-edge cracked specimen for mixed mode (Fig. 23);
* :mod:`meshes.notched_strip`: upper half of an edge-notched strip (demos/notched_strip.py; a
  structured dolfinx mesh, no gmsh).

:func:`read_msh` (:mod:`meshes.from_file`) makes a :class:`Specimen` of any gmsh ``.msh`` file
with named physical groups.

gmsh runs on rank 0 only; units are mm. Each module has ``RESOLUTIONS`` (named
:class:`MeshSizes`, including a coarse "quick" one for CI). :func:`build` picks a builder and
a resolution by name::

    from meshes import build
    specimen = build("single_edge_crack", comm, resolution="quick")
    top = specimen.tag("top")

The dimensions and where they come from are in meshes/README.md.
"""

from __future__ import annotations

from meshes import double_edge_crack, notched_strip, plate_hole, single_edge_crack
from meshes.common import THICKNESS, MeshSizes, RefinementBox, Specimen, SpecimenError
from meshes.from_file import read_msh

__all__ = [
    "BUILDERS",
    "THICKNESS",
    "MeshSizes",
    "RefinementBox",
    "Specimen",
    "SpecimenError",
    "build",
    "double_edge_crack",
    "notched_strip",
    "plate_hole",
    "read_msh",
    "resolutions",
    "single_edge_crack",
]

_MODULES = {m.NAME: m for m in (plate_hole, single_edge_crack, double_edge_crack,
                                 notched_strip)}

#: Specimen name -> builder function.
BUILDERS = {name: module.build for name, module in _MODULES.items()}


def _module(name: str):
    try:
        return _MODULES[name]
    except KeyError:
        raise SpecimenError(f"unknown specimen {name!r}; known: {sorted(_MODULES)}") from None


def resolutions(name: str) -> dict[str, MeshSizes]:
    """Named element sizes of specimen ``name`` (always including "quick")."""
    return dict(_module(name).RESOLUTIONS)


def build(name: str, comm=None, resolution: str = "quick", **kwargs) -> Specimen:
    """Build specimen ``name`` at the named ``resolution``; ``kwargs`` (h_min, h_max, h_hole,
    transition, write_msh, dimensions or single dimension fields) override it. Collective."""
    module = _module(name)
    try:
        sizes = module.RESOLUTIONS[resolution]
    except KeyError:
        raise SpecimenError(f"{name}: unknown resolution {resolution!r}; "
                            f"known: {sorted(module.RESOLUTIONS)}") from None
    return module.build(comm, **(sizes.as_kwargs() | kwargs))
