"""Contour error on any path: the distance from each actual position to the nearest point of the commanded path."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from xytable.analysis.metrics import BLOCK
from xytable.core.validate import InputError

# Long segments of the commanded polyline (a step's jump, a sparse path) are split to this vertex
# spacing.  Along a segment, and along a curve closer than its radius of curvature, the distance
# from a point grows monotonically away from its foot, so the nearest vertices are the ends of the
# nearest segment: the search is exact there; NEIGHBOURS covers corners and crossings.
SPACING_M = 1e-3
NEIGHBOURS = 4  # nearest vertices whose adjacent segments are searched exactly


def densify(path: np.ndarray, spacing_m: float = SPACING_M) -> np.ndarray:
    """The polyline through ``path`` (n, 2) with extra vertices so no segment is longer than ``spacing_m``."""
    seg = np.diff(path, axis=0)
    length = np.hypot(seg[:, 0], seg[:, 1])
    keep = length > 0
    seg, length, start = seg[keep], length[keep], path[:-1][keep]
    if len(seg) == 0:
        return path[:1]
    pieces = np.maximum(1, np.ceil(length / spacing_m).astype(int))
    idx = np.repeat(np.arange(len(seg)), pieces)
    frac = (np.arange(pieces.sum()) - np.repeat(np.cumsum(pieces) - pieces, pieces)) / np.repeat(pieces, pieces)
    return np.vstack([start[idx] + seg[idx] * frac[:, None], path[-1:]])


def distance_to_polyline(points: np.ndarray, polyline: np.ndarray, tree: Any = None) -> np.ndarray:
    """Distance (m) from each point (n, 2) to the polyline (m, 2), exact on the segments searched.

    ``tree``: the polyline's ``cKDTree``, when the caller queries one polyline many times.
    """
    if len(polyline) == 1:
        return np.hypot(*(points - polyline[0]).T)
    from scipy.spatial import cKDTree  # imported here: 0.2 s that a command which never evaluates should not pay

    _, near = (tree or cKDTree(polyline)).query(points, k=min(NEIGHBOURS, len(polyline)))
    near = near.reshape(len(points), -1)
    best = np.full(len(points), np.inf)
    for j in range(near.shape[1]):
        for first in (near[:, j] - 1, near[:, j]):  # the segments before and after each vertex
            a = np.clip(first, 0, len(polyline) - 2)
            p0, p1 = polyline[a], polyline[a + 1]
            d = p1 - p0
            u = np.clip(np.einsum("ij,ij->i", points - p0, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300), 0, 1)
            best = np.minimum(best, np.hypot(*(points - (p0 + u[:, None] * d)).T))
    return best


def path_distances_m(
    points: np.ndarray,
    t: np.ndarray,
    ref: np.ndarray,
    *,
    period_s: float,
    corners: np.ndarray | None = None,
    distance: Callable[[np.ndarray], np.ndarray | None] | None = None,
) -> np.ndarray:
    """Distance (m) of each point (n, 2) to the commanded path.

    ``distance`` gives it exactly where the path has a closed form (the circle); else the path is the
    polygon through ``corners`` where it is one (exact too, and a few segments to search), else one
    period of the reference ``ref`` at times ``t``, closed, as a polyline.
    """
    return distance_function(points[:1], t, ref, period_s=period_s, corners=corners, distance=distance)(points)


def contour_metrics(
    t: np.ndarray,
    ref: np.ndarray,
    pos: np.ndarray,
    *,
    from_s: float,
    period_s: float,
    corners: np.ndarray | None = None,
    distance: Callable[[np.ndarray], np.ndarray | None] | None = None,
) -> dict[str, Any]:
    """Max and RMS contour error after ``from_s``, against the commanded path (:func:`path_distances_m`),
    a block of samples at a time: the run's length costs no temporaries."""
    i0 = int(np.searchsorted(t, from_s))  # t is sorted: a slice, a view rather than a masked copy
    if i0 >= len(t):
        raise InputError(f"no samples after the {from_s:.3g} s run-in")
    measure = distance_function(pos[i0 : i0 + 1], t, ref, period_s=period_s, corners=corners, distance=distance)
    worst, squares = 0.0, 0.0
    for b in range(i0, len(t), BLOCK):
        err = measure(pos[b : b + BLOCK])
        worst, squares = float(np.maximum(worst, err.max())), squares + float(np.dot(err, err))  # NaN stays NaN
    return {
        "max_contour_error_m": worst,
        "rms_contour_error_m": math.sqrt(squares / (len(t) - i0)),
        "contour_evaluated_from_s": float(t[i0]),
    }


def distance_function(
    probe: np.ndarray, t: np.ndarray, ref: np.ndarray, **geometry: Any
) -> Callable[[np.ndarray], np.ndarray]:
    """:func:`path_distances_m` as a function of the points, its polyline (if it needs one) made once;
    ``probe``, a point or a few, tells whether the path's closed form applies."""
    distance = geometry["distance"]
    if distance is not None and distance(probe) is not None:
        return distance
    corners = geometry["corners"]
    one = ref[t < t[0] + geometry["period_s"]] if corners is None else corners
    polyline = densify(np.vstack([one, one[:1]]))
    if len(polyline) == 1:
        return lambda points: distance_to_polyline(points, polyline)
    from scipy.spatial import cKDTree

    tree = cKDTree(polyline)
    return lambda points: distance_to_polyline(points, polyline, tree)


class PathDistance:
    """The distance (m) of points (n, 2) to one commanded path, set up once and queried often.

    Exact where the path has a closed form, or is a polygon (every edge searched: a polygon has few);
    else one period of its reference sampled every ``sample_s``, as a closed polyline (as
    :func:`path_distances_m`), searched through a KD-tree built here once.
    """

    def __init__(self, path: Any, sample_s: float) -> None:
        self._exact = path.distance_m if path.distance_m(np.zeros((1, 2))) is not None else None
        self._edges: tuple[np.ndarray, np.ndarray] | None = None
        if self._exact is not None:
            return
        corners = path.corners()
        if corners is not None:
            closed = np.vstack([corners, corners[:1]])
            self._edges = (closed[:-1], np.diff(closed, axis=0))
            return
        from scipy.spatial import cKDTree

        one = path.sample(np.arange(0.0, path.period_s, sample_s))[0]
        self._polyline = densify(np.vstack([one, one[:1]]))
        self._tree = cKDTree(self._polyline)

    def __call__(self, points: np.ndarray) -> np.ndarray:
        if self._exact is not None:
            return self._exact(points)
        if self._edges is not None:
            p0, d = self._edges  # (m, 2) each
            rel = points[:, None, :] - p0[None, :, :]
            u = np.clip(np.sum(rel * d, axis=2) / np.maximum(np.sum(d * d, axis=1), 1e-300), 0.0, 1.0)
            gap = rel - u[:, :, None] * d
            return np.sqrt(np.min(np.sum(gap * gap, axis=2), axis=1))
        return distance_to_polyline(points, self._polyline, self._tree)
