"""Mirror images of a source across the symmetry sides of a rectangle (the half-model rule).

A ``symmetry`` side (v.n = 0, no shear traction) makes the domain one half (or quarter, or a
periodic strip) of a symmetric full model: the full model is the domain unfolded across its
symmetry sides, and each source of the scene stands for itself and its mirror images there.
What that means for a source's Gaussian G (:mod:`fenics_rockfrac.sources`):

- A source **centred on a symmetry side** is its own mirror image: it is the full model's
  source on the plane, and the half model carries the half of it the domain holds (a quarter
  at a corner of two symmetry sides). Nothing is rescaled: the mirror half carries the rest.
  A point force there keeps its component along the side; its component normal to the side
  is cancelled by its mirror (refused by the scene validation).
- A source **off the side whose Gaussian crosses it** has a distinct mirror source (the full
  model holds both); the domain carries its own share and the tail of the mirror's Gaussian.
- A cut by any **other** side (free, absorbing, loaded) is scaled back: the load is the asked
  force or moment, as a source at a free surface (Lamb's problem) applies all of it (with a
  one-line warning, for an absorbing side the source would better lie inside).

The images come from the rectangle's symmetry sides only: the side's part nearest the source
(the foot of the perpendicular; later ``[[boundary]]`` parts win where they overlap, as for
the facets) decides whether a side mirrors. A wellbore's curved sides never mirror.

Each image is a group element x -> (sx x + bx, sy y + by) of the reflections; the unfolded
domain's integral of G is the sum over the elements of the domain's integrals of the image
Gaussians, and a source fixed by some elements (on a side) counts once in the load.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from fenics_rockfrac.errors import SceneError

if TYPE_CHECKING:
    from fenics_rockfrac.scene.schema import Scene

__all__ = ["CUTOFF", "SourceImages", "source_images", "symmetry_sides"]

CUTOFF = 7.0  # Gaussians are dropped beyond CUTOFF radii (G < e^-49 of its peak)
MAX_IMAGES = 64  # images per axis (a narrow strip of two symmetry sides repeats the source)


@dataclass(frozen=True)
class SourceImages:
    """A source and its images: centres, the signs of the reflection, the source's share.

    Attributes:
        centres: (n, 2) image centres (the source itself among them).
        signs: (n, 2) the reflection of each image (+1 or -1 per axis): a point force
            (fx, fy) maps to (sx fx, sy fy).
        share: 1 / (the number of elements fixing the source): 1 off every symmetry side,
            1/2 on one, 1/4 at a corner of two.
        sides: The symmetry sides that mirror the source, and whether it lies on each.
    """

    centres: np.ndarray
    signs: np.ndarray
    share: float
    sides: tuple[tuple[str, bool], ...]


def _part_kind(sc: Scene, side: str, s: float) -> str:
    """The kind of the boundary part of ``side`` covering the coordinate s along it."""
    kind = "free"
    for b in sc.boundary:  # later parts win where they overlap (as Domain tags facets)
        if b.side == side and (b.interval is None or b.interval[0] <= s <= b.interval[1]):
            kind = b.kind
    return kind


def symmetry_sides(sc: Scene, x: Any) -> list[tuple[str, int, float]]:
    """The rectangle sides that mirror a point x: (side, axis, coordinate of the side line)."""
    g = sc.geometry
    if g.kind != "rectangle":
        return []
    x0, y0 = g.origin
    x1, y1 = x0 + g.width, y0 + g.height
    foot = {"left": min(max(x[1], y0), y1), "right": min(max(x[1], y0), y1),
            "bottom": min(max(x[0], x0), x1), "top": min(max(x[0], x0), x1)}
    lines = {"left": (0, x0), "right": (0, x1), "bottom": (1, y0), "top": (1, y1)}
    return [(side, *lines[side]) for side in ("left", "right", "bottom", "top")
            if _part_kind(sc, side, foot[side]) == "symmetry"]


def _axis_images(xs: float, lines: list[float], lo: float, hi: float, reach: float,
                 tol: float, key: str) -> list[tuple[int, float]]:
    """(sign, centre) along one axis for 0, 1 or 2 mirror lines, those within reach of [lo, hi]."""
    if not lines:
        return [(1, xs)]
    if len(lines) == 1:
        a = lines[0]
        return [(1, xs), (-1, 2 * a - xs)]
    a, b = min(lines), max(lines)
    period = 2 * (b - a)
    kmax = math.ceil((reach + (hi - lo)) / period) + 1
    if 2 * kmax + 1 > MAX_IMAGES:
        raise SceneError(f"{key}.radius: its Gaussian spans more than {MAX_IMAGES} mirror "
                         "images across the two symmetry sides; lower the radius below the "
                         "strip's width")
    out = [(sg, sg * xs + c + k * period) for k in range(-kmax, kmax + 1)
           for sg, c in ((1, 0.0), (-1, 2 * a))]
    return [(sg, c) for sg, c in out if lo - reach - tol <= c <= hi + reach + tol]


def source_images(sc: Scene, src: Any, index: int = 0) -> SourceImages:
    """The images of ``src`` across the symmetry sides within reach of its Gaussian.

    Args:
        sc: The validated scene.
        src: One of its sources.
        index: Its position in ``[[source]]`` (for messages).

    Returns:
        The :class:`SourceImages` (just the source itself where no symmetry side is near).
    """
    xs = np.asarray(src.x, dtype=float)
    reach = CUTOFF * float(src.radius)
    g = sc.geometry
    near = [(side, ax, at) for side, ax, at in symmetry_sides(sc, xs)
            if abs(xs[ax] - at) < reach]
    if not near:
        return SourceImages(xs[None, :].copy(), np.ones((1, 2)), 1.0, ())
    tol = 1e-9 * max(g.width, g.height)
    box = ((g.origin[0], g.origin[0] + g.width), (g.origin[1], g.origin[1] + g.height))
    per_axis = [_axis_images(float(xs[ax]), [at for _, a, at in near if a == ax], *box[ax],
                             reach, tol, f"source[{index}]") for ax in (0, 1)]
    fixed = [sum(1 for _, c in imgs if abs(c - xs[ax]) <= tol) for ax, imgs in
             enumerate(per_axis)]
    centres, signs = [], []
    for sx, cx in per_axis[0]:
        for sy, cy in per_axis[1]:
            centres.append((cx, cy))
            signs.append((sx, sy))
    sides = tuple((side, abs(xs[ax] - at) <= tol) for side, ax, at in near)
    return SourceImages(np.array(centres), np.array(signs, dtype=float),
                        1.0 / (fixed[0] * fixed[1]), sides)
