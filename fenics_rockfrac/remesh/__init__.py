"""The geometric core of h-adaptive crack meshing with topology changes (serial, NumPy).

A :class:`TriMesh` (arrays, adjacency, boundary and crack tags, stable vertex and cell ids, a
parent log) and the edits on it, each returning a :class:`Change` (cids removed and added,
vids created and moved):

- :meth:`TriMesh.split_edge`, :meth:`TriMesh.split_cell`, :meth:`TriMesh.flip`,
  :meth:`TriMesh.move_vertex`: the local primitives;
- :func:`insert_segment`: a straight crack segment as a chain of edges exactly on its ray;
- :func:`refine_to`, :func:`refine_near`: conforming longest-edge bisection to a size field;
- :func:`flip_edges`, :func:`smooth`, :func:`repair`: raise the minimum angle;
- :func:`coarsen`: edge collapse of free vertices toward a target size;
- :func:`remove_slivers`: flips and collapses, also of crack and boundary vertices on straight
  runs (the geometry kept exactly), of cells with a tiny inscribed diameter;
- :func:`transfer`, :func:`transfer_facet_fields`: conservative transfer of the DG state and
  of the crack facet fields onto the edited mesh; :func:`state_energy`: energy and momentum.

New vertices get new vids (so per-vertex data keyed by vid, e.g. Weibull strengths, can be
drawn for them); cells are matched across meshes by cid.

A crack step, typically::

    old = mesh.copy()                                   # snapshot: the transfer's source
    res = insert_segment(mesh, tip, theta, length, crack_id)
    refine_near(mesh, tips=mesh.x[[res.vertices[-1]]], h_tip=h / 8, radius=2 * h)
    repair(mesh, 20.0, region=np.array(res.vertices), slide=np.array(res.vertices[1:-1]))
    y = transfer(old, mesh, y, p)                       # (nc, 5 nb) DG coefficients
    fields, fresh = transfer_facet_fields(old, mesh, fields, p, fill={"eta": 1.0})

Serial, plain arrays: a caller builds the :class:`TriMesh` from its mesh's vertices and cells
(DG coefficients in the cells' vertex order, see :func:`reorient`) and rebuilds its mesh from
``mesh.x`` and ``mesh.cells``.
"""

from fenics_rockfrac.remesh.mesh import (
    BOUNDARY,
    CRACK,
    FREE,
    Change,
    TriMesh,
    rectangle_sides,
    triangle_areas,
    triangle_diameters,
    triangle_inscribed_diameters,
    triangle_min_angles,
)
from fenics_rockfrac.remesh.quality import EditMemo, coarsen, flip_edges, repair, smooth
from fenics_rockfrac.remesh.refine import (
    refine_near,
    refine_to,
    segment_size,
    tip_size,
)
from fenics_rockfrac.remesh.segment import SegmentResult, insert_segment
from fenics_rockfrac.remesh.slivers import SLIVER_AIM, remove_slivers, run_neighbours
from fenics_rockfrac.remesh.transfer import (
    ancestor_pairs,
    clip_triangles,
    dg_element,
    reorient,
    reversed_nodes,
    state_energy,
    transfer,
    transfer_facet_fields,
)

__all__ = ["BOUNDARY", "CRACK", "FREE", "SLIVER_AIM", "Change", "EditMemo", "SegmentResult",
           "TriMesh", "ancestor_pairs", "clip_triangles", "coarsen", "dg_element", "flip_edges",
           "insert_segment", "rectangle_sides", "refine_near", "refine_to",
           "remove_slivers", "reorient", "repair", "reversed_nodes", "run_neighbours",
           "segment_size", "smooth", "state_energy", "tip_size", "transfer",
           "transfer_facet_fields", "triangle_areas", "triangle_diameters",
           "triangle_inscribed_diameters", "triangle_min_angles"]
