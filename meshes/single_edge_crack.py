"""Single-edge cracked specimen with a load-grip and a fixture-grip hole (paper Sec. 4.2-4.3,
Fig. 13; experiments of Fereidoonnezhad et al. 2021, Acta Biomater. 127).

A ``width`` x ``height`` rectangle, x in [0, W], y in [-H/2, H/2] (origin at the notch mouth
on the left edge, mid height). A U-notch (a slit of width 2 rho with a semicircular tip) runs
from the left edge along y = 0 to the tip at x = ``crack_length``. Two circular holes of
``pin_radius`` on the vertical centre line x = W/2 at y = +/- ``pin_offset`` take the rigid
pins: the top one (``load_hole``) moves in y, the bottom one (``fixture_hole``) is fixed::

    (0, H/2) ________top________ (W, H/2)
            |                   |
            |       ( O )  load_hole
            |                   |
      left  |====crack==>.......| right     (refined box along y = 0 ahead of the tip)
            |                   |
            |       ( O )  fixture_hole
            |___________________|
    (0,-H/2)       bottom        (W, -H/2)

Boundary groups: ``left`` (both pieces of the left edge), ``right``, ``top``, ``bottom``,
``crack`` (both notch faces and the tip), ``load_hole``, ``fixture_hole``; surface group
``specimen``. The mesh is h_min (paper: 50 um) in the box ``crack_length - refine_behind <= x
<= W``, ``|y| <= refine_half_height`` and h_max elsewhere. The dimensions are assumptions (the
paper's Fig. 13 is missing); see meshes/README.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from meshes.common import (
    BoundaryPath,
    MeshSizes,
    RefinementBox,
    Specimen,
    SpecimenError,
    add_physical_groups,
    build_specimen,
    check_positive,
    circle_path,
    replace_dimensions,
    size_field,
)

__all__ = ["GROUPS", "NAME", "RESOLUTIONS", "SingleEdgeCrackDimensions", "build"]

NAME = "single_edge_crack"

#: Physical-group names: boundary groups, then the surface group.
GROUPS = ("bottom", "right", "top", "left", "crack", "load_hole", "fixture_hole", "specimen")


@dataclass(frozen=True)
class SingleEdgeCrackDimensions:
    """Geometry of the single-edge cracked specimen, mm (all assumed, see meshes/README.md).

    Attributes:
        width: specimen width along x (crack direction).
        height: specimen length along y (loading direction).
        crack_length: notch length from the left edge to the tip, a.
        notch_tip_radius: radius rho of the semicircular notch tip = half the notch width.
        pin_radius: radius of both grip holes = radius of the rigid pins that fill them.
        pin_offset: distance of each hole centre from the crack plane y = 0.
        refine_half_height: half-height of the box meshed at h_min around y = 0.
        refine_behind: how far the box reaches behind the notch tip (x = a - refine_behind).
    """

    width: float = 20.0
    height: float = 60.0
    crack_length: float = 12.0
    notch_tip_radius: float = 0.15
    pin_radius: float = 4.5
    pin_offset: float = 20.0
    refine_half_height: float = 1.0
    refine_behind: float = 1.0

    def __post_init__(self):
        owner = "SingleEdgeCrackDimensions"
        check_positive(owner, width=self.width, height=self.height,
                       crack_length=self.crack_length, notch_tip_radius=self.notch_tip_radius,
                       pin_radius=self.pin_radius, pin_offset=self.pin_offset,
                       refine_half_height=self.refine_half_height,
                       refine_behind=self.refine_behind)
        if not self.notch_tip_radius < self.crack_length < self.width:
            raise SpecimenError(f"{owner}: crack_length = {self.crack_length} mm must lie in "
                                f"(notch_tip_radius, width) = ({self.notch_tip_radius}, "
                                f"{self.width}) mm")
        if self.pin_radius >= 0.5 * self.width:
            raise SpecimenError(f"{owner}: pin_radius = {self.pin_radius} mm must be < width/2 "
                                f"= {0.5 * self.width} mm")
        top_gap = 0.5 * self.height - self.pin_offset - self.pin_radius
        if top_gap <= 0:
            raise SpecimenError(f"{owner}: pin_offset + pin_radius = "
                                f"{self.pin_offset + self.pin_radius} mm must be < height/2 = "
                                f"{0.5 * self.height} mm (the holes must lie inside)")
        bottom_gap = self.pin_offset - self.pin_radius - self.refine_half_height
        if bottom_gap <= 0:
            raise SpecimenError(f"{owner}: pin_offset - pin_radius = "
                                f"{self.pin_offset - self.pin_radius} mm must exceed "
                                f"refine_half_height = {self.refine_half_height} mm")
        if not self.notch_tip_radius < self.refine_half_height:
            raise SpecimenError(f"{owner}: refine_half_height = {self.refine_half_height} mm "
                                f"must exceed notch_tip_radius = {self.notch_tip_radius} mm")

    @property
    def load_hole_centre(self) -> tuple[float, float]:
        """Centre of the top (load-grip) hole, mm."""
        return (0.5 * self.width, self.pin_offset)

    @property
    def fixture_hole_centre(self) -> tuple[float, float]:
        """Centre of the bottom (fixture-grip) hole, mm."""
        return (0.5 * self.width, -self.pin_offset)

    @property
    def crack_tip(self) -> tuple[float, float]:
        """Notch tip, mm."""
        return (self.crack_length, 0.0)

    @property
    def ligament(self) -> float:
        """Uncracked width ahead of the tip, mm."""
        return self.width - self.crack_length

    @property
    def grip_gap(self) -> float:
        """Clear distance between the two holes (hole edge to hole edge), mm."""
        return 2.0 * (self.pin_offset - self.pin_radius)


#: Element sizes (mm): the paper's mesh (smallest element 50 um) and a "quick" one for CI.
RESOLUTIONS: dict[str, MeshSizes] = {
    "quick": MeshSizes(h_min=0.3, h_max=2.5, h_hole=0.8),
    "paper": MeshSizes(h_min=0.05, h_max=1.0),
}


def refinement_box(dim: SingleEdgeCrackDimensions) -> RefinementBox:
    """The region meshed at h_min: the crack plane from just behind the tip to the right edge."""
    return RefinementBox(x_min=dim.crack_length - dim.refine_behind, x_max=dim.width,
                         y_min=-dim.refine_half_height, y_max=dim.refine_half_height)


def add_notch(path: BoundaryPath, mouth_x: float, y: float, length: float, rho: float,
              direction: int, label: str) -> BoundaryPath:
    """Append a U-notch to ``path``, which must stand at the face point (mouth_x, y + rho·s).

    ``direction`` +1 cuts in the +x direction (notch in the left edge, walked downwards,
    s = +1), -1 in the -x direction (notch in the right edge, walked upwards, s = -1).
    Pieces: first face, two quarter arcs of the tip, second face, all labelled ``label``;
    the path ends at (mouth_x, y - rho·s).
    """
    d = float(direction)
    s = d  # the face first met: upper for a left notch walked downwards, lower for a right one
    centre = (mouth_x + d * (length - rho), y)
    tip = (mouth_x + d * length, y)
    path.line_to((centre[0], y + s * rho), label)
    path.arc_to(tip, centre, label)
    path.arc_to((centre[0], y - s * rho), centre, label)
    path.line_to((mouth_x, y - s * rho), label)
    return path


def build(comm=None, h_min: float = 0.05, h_max: float = 1.0, h_hole: float | None = None,
          transition: float | None = None, *,
          dimensions: SingleEdgeCrackDimensions | None = None,
          write_msh: str | Path | None = None, verbosity: int = 0,
          **dimension_overrides: float) -> Specimen:
    """Mesh the single-edge cracked specimen (collective; gmsh on rank 0 only).

    Args:
        comm: MPI communicator (default COMM_WORLD).
        h_min: element size along the expected crack path (y = 0 ahead of the tip), mm
            (paper: 0.05; use :data:`RESOLUTIONS` "quick" for fast runs).
        h_max: element size far from it, mm.
        h_hole: element size on the grip holes, mm (default min(h_max, 2 pi R / 48), i.e. 48
            elements per hole, fine enough for the pin contact).
        transition: width of the graded layer around the box, mm (default (h_max-h_min)/0.3).
        dimensions: a :class:`SingleEdgeCrackDimensions` (default: the documented values).
        write_msh: also write the gmsh mesh to this .msh path (for inspection).
        verbosity: 0 silent, 1 gmsh messages, 2 gmsh debug output.
        **dimension_overrides: fields of :class:`SingleEdgeCrackDimensions`.

    Returns:
        :class:`~meshes.common.Specimen` with groups :data:`GROUPS`.
    """
    dim = replace_dimensions(SingleEdgeCrackDimensions, dimensions, dimension_overrides)
    if h_hole is None:
        h_hole = min(h_max, max(h_min, 2.0 * math.pi * dim.pin_radius / 48))
    sizes = MeshSizes(h_min=h_min, h_max=h_max, h_hole=h_hole, transition=transition)
    box = refinement_box(dim)

    def draw(gmsh):
        geo = gmsh.model.geo
        W, H2, a, rho = dim.width, 0.5 * dim.height, dim.crack_length, dim.notch_tip_radius
        outer = (BoundaryPath(geo, (0.0, -H2))
                 .line_to((W, -H2), "bottom")
                 .line_to((W, H2), "right")
                 .line_to((0.0, H2), "top")
                 .line_to((0.0, rho), "left"))
        add_notch(outer, 0.0, 0.0, a, rho, +1, "crack")
        outer.line_to((0.0, -H2), "left")
        load = circle_path(geo, dim.load_hole_centre, dim.pin_radius, "load_hole")
        fixture = circle_path(geo, dim.fixture_hole_centre, dim.pin_radius, "fixture_hole")
        surface = geo.addPlaneSurface([outer.close(), load.close(), fixture.close()])
        geo.synchronize()
        boundary = outer.groups() | load.groups() | fixture.groups()
        groups = add_physical_groups(gmsh, boundary, "specimen", [surface])
        size_field(gmsh, sizes, box, hole_curves=boundary["load_hole"] + boundary["fixture_hole"],
                   h_hole=sizes.h_hole)
        return groups

    return build_specimen(comm, NAME, draw, dim, sizes, box, write_msh=write_msh,
                          verbosity=verbosity)
