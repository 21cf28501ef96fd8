"""Make the built-in good-quality Delaunay study mesh with Triangle (run once; output is shipped).

    pip install triangle
    python scripts/make_study_meshes.py

Writes ``src/tripart/data/delaunay.npz``: a quality Delaunay mesh of the unit
disk (a 40-gon), made by Shewchuk's Triangle through the ``triangle`` package
with a 30 degree minimum-angle constraint (``q30``) and a maximum area
(``a0.004``). The file holds ``points``, ``triangles``, ``lines`` (the boundary
segments) and ``line_tags`` (all 1: the boundary).
"""

from pathlib import Path

import numpy as np
import triangle

n = 40
t = 2 * np.pi * np.arange(n) / n
vertices = np.column_stack([np.cos(t), np.sin(t)])
segments = np.column_stack([np.arange(n), (np.arange(n) + 1) % n])
out = triangle.triangulate({"vertices": vertices, "segments": segments}, "pq30a0.004")
points = out["vertices"]
triangles = out["triangles"]
# Triangle returns counter-clockwise triangles; check rather than assume
u, v = points[triangles[:, 1]] - points[triangles[:, 0]], points[triangles[:, 2]] - points[triangles[:, 0]]
assert (u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0] > 0).all()
lines = out["segments"]
dest = Path(__file__).resolve().parents[1] / "src" / "tripart" / "data" / "delaunay.npz"
np.savez_compressed(
    dest,
    points=points,
    triangles=triangles.astype(np.int32),
    lines=lines.astype(np.int32),
    line_tags=np.ones(len(lines), dtype=np.int32),
)
print(f"{dest}: {len(points)} points, {len(triangles)} triangles, {len(lines)} boundary segments")
