"""New boundary points onto the true geometry, checked (:doc:`/guide/geometry`).

After a level of refinement, the new points that lie on a tagged line (2-D and
3-D) or, on a 3-D surface mesh, anywhere on the surface, are moved by the
geometry, each with the tag of its parent entity: the line it was cut from
(dimension 1), else, in 3-D, the triangle it lies in (dimension 2). The tags are
the first of the geometry's :func:`~tripart.geometry.tag_keys` that the mesh
carries (line data for lines, cell data for triangles; 0 when it has none).
Every child that has a moved point is then measured with the certified
orientation of :mod:`tripart.core.robust`: in 2-D it must keep its parent's
orientation, on a surface its normal must not turn against its parent's, and
it must not be flat. Otherwise a ``ValueError`` names the input triangle, the
point and where it was to go, and nothing is returned. Point data keeps its
interpolated values at the moved points.
"""

from __future__ import annotations

import numpy as np

from ..core.mesh import TriMesh
from ..core.robust import _columns, _measure, _measure_rows, _same_side
from ..geometry import as_geometry, project, tag_keys


def prepare(mesh: TriMesh, geometry: object) -> tuple[object, str | None]:
    """``geometry`` as a callable and the data key its tags come from, for ``mesh``.

    ``ValueError`` for a 2-D mesh without lines (no point would ever move)."""
    g = as_geometry(geometry)
    if mesh.dim == 2 and len(mesh.lines) == 0:
        raise ValueError(
            "geometry= moves the new points on the mesh's lines, and this 2-D mesh has "
            "none: give it its boundary lines with their tags (from Gmsh: physical curves)"
        )
    data = mesh.line_data if mesh.dim == 2 else mesh.cell_data
    keys = tag_keys(g)
    key = next((k for k in keys if k in data), None)
    if key is None and mesh.dim == 3 and len(mesh.lines):
        key = next((k for k in keys if k in mesh.line_data), None)
    return g, key


def _tags(data, key: str | None, n: int) -> np.ndarray:
    if key is None or key not in data:
        return np.zeros(n, dtype=np.int64)
    return np.asarray(data[key]).reshape(n, -1)[:, 0].astype(np.int64)


def has_curves(mesh: TriMesh, key: str | None) -> bool:
    """Whether the lines of ``mesh`` name entities: always in 2-D; on a surface, only
    when they carry the tag array ``key`` (untagged lines' points go onto the surface)."""
    return len(mesh.lines) > 0 and (mesh.dim == 2 or (key is not None and key in mesh.line_data))


def targets(n_old: int, mesh: TriMesh, key: str | None) -> tuple[np.ndarray, ...]:
    """The points of ``mesh`` from ``n_old`` on that move: ids, tags and dimensions.

    A point on a line takes the line's tag (the first line that has it), else in
    3-D the tag of the first triangle that has it (see :func:`has_curves`)."""
    ids, tags, dims = [], [], []
    if has_curves(mesh, key):
        flat = mesh.lines.ravel()
        at = np.flatnonzero(flat >= n_old)
        ids.append(flat[at])
        tags.append(np.repeat(_tags(mesh.line_data, key, len(mesh.lines)), 2)[at])
        dims.append(np.ones(len(at), dtype=np.int64))
    if mesh.dim == 3:
        flat = mesh.triangles.ravel()
        at = np.flatnonzero(flat >= n_old)
        ids.append(flat[at])
        tags.append(np.repeat(_tags(mesh.cell_data, key, mesh.n_triangles), 3)[at])
        dims.append(np.full(len(at), 2, dtype=np.int64))
    if not ids:
        z = np.zeros(0, dtype=np.int64)
        return z, z, z
    pid = np.concatenate(ids).astype(np.int64)
    first = np.unique(pid, return_index=True)[1]  # lines come first: a line's tag wins
    return pid[first], np.concatenate(tags)[first], np.concatenate(dims)[first]


def moved_points(
    geometry: object, points: np.ndarray, ids: np.ndarray, tags: np.ndarray, dims: np.ndarray,
    key: str | None,
) -> np.ndarray:  # fmt: skip
    """New coordinates ``(len(ids), d)`` of the points ``ids``, by dimension."""
    out = np.take(points, ids, axis=0)
    for dim in np.unique(dims).tolist():
        sel = dims == dim
        out[sel] = project(geometry, out[sel], tags[sel], int(dim), key)
    return out


def apply_moves(
    geometry: object, points: np.ndarray, ids: np.ndarray, tags: np.ndarray, dims: np.ndarray,
    key: str | None,
) -> tuple[np.ndarray, ...] | None:  # fmt: skip
    """The points ``ids`` moved by ``geometry`` (:func:`moved_points`): ``(points, moved,
    ids, tags, old, new)``, a copy of ``points`` with the moves, the mask of the points
    that moved, and the ids, tags, old and new coordinates of those only; ``None`` when
    none moved."""
    if len(ids) == 0:
        return None
    new = moved_points(geometry, points, ids, tags, dims, key)
    old = np.take(points, ids, axis=0)
    changed = (new != old).any(axis=1)
    if not changed.any():
        return None
    ids, tags, new, old = ids[changed], tags[changed], new[changed], old[changed]
    out = np.array(points)
    out[ids] = new
    moved = np.zeros(len(out), dtype=bool)
    moved[ids] = True
    return out, moved, ids, tags, old, new


def bad_children(points: np.ndarray, children: np.ndarray, parents_xyz: np.ndarray) -> np.ndarray:
    """``(r,)`` bool: children ``(r, 3)`` of ``points`` that are flat, or whose
    certified orientation (2-D) or normal (3-D) differs from that of their parent
    triangle ``parents_xyz (r, 3, d)``."""
    kid = _measure_rows(points, children)
    local = np.arange(3 * len(children), dtype=np.int64).reshape(-1, 3)
    par = _measure(_columns(parents_xyz.reshape(-1, points.shape[1])), local)
    if points.shape[1] == 2:
        ok = (kid.sign == par.sign) & (kid.sign != 0)
    else:
        assert par.normal is not None and par.error is not None  # a 3-D measure
        ok = _same_side(kid, par.normal, par.error) & (par.sign != 0)
    return kid.flat | ~ok


def refuse(
    root: int, level: int | None, point: int, old: np.ndarray, new: np.ndarray, tag: int,
    flat: bool, cell: str = "triangle",
) -> None:  # fmt: skip
    """The one-line ``ValueError`` for a move that would spoil a child of input ``cell``."""
    where = f" (level {level})" if level is not None else ""
    what = "flat" if flat else "inverted"
    raise ValueError(
        f"moving new point {point} (tag {tag}) from {np.round(old, 12).tolist()} onto the "
        f"geometry at {np.round(new, 12).tolist()} would leave a child of input {cell} "
        f"{root}{where} {what}; nothing was moved: refine the input near there first, "
        "or check the geometry and the tags"
    )


def onto_geometry(
    before: TriMesh, after: TriMesh, parent: np.ndarray, geometry: object, key: str | None,
    root: np.ndarray | None = None, level: int | None = None,
) -> TriMesh:  # fmt: skip
    """``after`` (one level of refinement of ``before``, ``parent`` its map into it) with
    its new points on lines (and, in 3-D, on the surface) moved by ``geometry``.

    ``root`` maps ``before``'s triangles into the input mesh, for the message. The
    mesh returned shares the triangles, data and topology of ``after``."""
    ids, tags, dims = targets(before.n_points, after, key)
    done = apply_moves(geometry, after.points, ids, tags, dims, key)
    if done is None:
        return after
    points, moved, ids, tags, old, new = done
    rows = np.flatnonzero(moved[after.triangles].any(axis=1))
    par = np.asarray(parent)[rows]
    parents_xyz = np.take(before.points, before.triangles[par], axis=0)
    bad = bad_children(points, after.triangles[rows], parents_xyz)
    if bad.any():
        j = int(np.flatnonzero(bad)[0])
        kid = after.triangles[rows[j]]
        p = int(kid[moved[kid]][0])
        i = int(np.searchsorted(ids, p))
        t = int(par[j])
        flat = bool(_measure_rows(points, kid[None, :]).flat[0])
        t_in = int(root[t]) if root is not None else t
        refuse(t_in, level, p, old[i], new[i], int(tags[i]), flat)
    mesh = TriMesh(points, after.triangles, after.point_data, after.cell_data, after.lines,
                   after.line_data, after.field_data, validate=False)  # fmt: skip
    return after._same_topology(mesh)
