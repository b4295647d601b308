"""Obstacles as JAX array pytrees, for a compiled planner that takes them as inputs.

:func:`flexgps.geometry.body_clearances` bakes its obstacles into the jitted caller as
constants, so every scene compiles its own executable. A planner that keeps the body clear in
its fitness (the chain planner's ``body = "self-motion"``, issue 13) takes the scene as an
input instead: :func:`obstacle_arrays` turns the obstacles into a tuple of array records (a
disk's centre and inflated radius; a convex polygon's counter-clockwise vertices and margin),
whose tree structure (which obstacle is a disk, how many vertices a polygon has) is static and
whose numbers are leaves. :func:`traced_body_clearances` is then the exact signed distance of
:mod:`._body` (the same formulas, the same functions) on those records, jittable and
vmappable over a population of configurations.
"""

from __future__ import annotations

from collections.abc import Sequence

import jax.numpy as jnp

from flexgps.geometry._body import _disk, _polygon
from flexgps.geometry._shapes import _check_obstacles, _ConvexPolygon, _Disk, _model

__all__ = ["obstacle_arrays", "traced_body_clearances"]


def obstacle_arrays(obstacles, dtype=jnp.float32) -> tuple:
    """The obstacles as a pytree of arrays in ``dtype`` (their shapes as the path avoids them).

    A :class:`~flexgps.geometry.obstacles.Triangle` is its circle unless its ``approximation``
    is 'polygon' (pass :func:`flexgps.planning.evaluate.exact_shapes` for the exact shapes).

    Returns:
      One record per obstacle, in order: a disk ``(centre (2,) m, inflated radius () m)`` or a
      polygon ``(vertices (K, 2) m counter-clockwise, margin () m)``.
    """
    out = []
    for ob in _check_obstacles(obstacles):
        model = _model(ob)
        if isinstance(model, _Disk):
            out.append(_Disk(jnp.asarray(model.center, dtype), jnp.asarray(model.radius, dtype)))
        else:
            out.append(_ConvexPolygon(jnp.asarray(model.vertices, dtype),
                                      jnp.asarray(model.margin, dtype)))
    return tuple(out)


def _polyline(model, points):
    a, b = points[..., :-1, :], points[..., 1:, :]
    sd, _ = (_disk if isinstance(model, _Disk) else _polygon)(model, a, b, jnp)
    return jnp.min(sd, axis=-1)


def traced_body_clearances(models: tuple, parts: Sequence, radii) -> jnp.ndarray:
    """Exact signed distances (m) of every part of a body to every obstacle record.

    Args:
      models: :func:`obstacle_arrays`' records (M of them; traced or concrete).
      parts: P polylines, each (..., N_p ≥ 2, 2) in m with the same leading shape.
      radii: (P,) half-thickness of each part, m.

    Returns:
      (..., M, P) signed distances, < 0 inside (as :func:`~flexgps.geometry.body_clearances`).
    """
    rows = [jnp.stack([_polyline(m, p) for p in parts], axis=-1) for m in models]
    sd = jnp.stack(rows, axis=-2)  # (..., M, P)
    return sd - jnp.asarray(radii, sd.dtype).reshape((1,) * (sd.ndim - 1) + (-1,))
