"""Triangle quality (SPEC section 4): small pure functions, vectorized."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .geometry import angles, areas, squared_edge_lengths

#: quality classes by eta: A (0.6, 1], B (0.3, 0.6], C (0, 0.3]
CLASS_BOUNDS = {"A": (0.6, 1.0), "B": (0.3, 0.6), "C": (0.0, 0.3)}


def eta(xyz: np.ndarray) -> np.ndarray:
    """Shape quality ``eta = 4 sqrt(3) A / (l1^2 + l2^2 + l3^2)`` of triangles ``(..., 3, d)``.

    Range ``[0, 1]``: 1 for the equilateral triangle, 0 for a flat one. It is
    invariant under similarity (scaling, rotation, reflection).
    """
    return 4.0 * np.sqrt(3.0) * areas(xyz) / squared_edge_lengths(xyz).sum(axis=-1)


def angles_deg(xyz: np.ndarray) -> np.ndarray:
    """Interior angles in degrees at the three vertices, ``(..., 3)``; they sum to 180."""
    return np.degrees(angles(xyz))


def quality_class(e: np.ndarray) -> np.ndarray:
    """Class letter per triangle from ``eta``: ``A`` (0.6, 1], ``B`` (0.3, 0.6], ``C`` (0, 0.3]."""
    e = np.asarray(e)
    return np.where(e > 0.6, "A", np.where(e > 0.3, "B", "C"))


def class_area_shares(e: np.ndarray, area: np.ndarray) -> dict[str, float]:
    """Share of the total area in each class (``A``, ``B``, ``C``), summing to 1."""
    e, area = np.asarray(e), np.asarray(area)
    total = area.sum()
    cls = quality_class(e)
    return {k: float(area[cls == k].sum() / total) if total > 0 else 0.0 for k in CLASS_BOUNDS}


@dataclass(frozen=True)
class Summary:
    """Quality statistics of a mesh. Angles in degrees."""

    triangles: int
    mean_eta: float
    min_eta: float
    min_angle: float
    max_angle: float
    class_area: dict[str, float]

    def as_dict(self) -> dict:
        return asdict(self)

    def format(self) -> str:
        """One line for humans."""
        c = self.class_area
        return (
            f"{self.triangles} triangles, eta mean {self.mean_eta:.4f} min {self.min_eta:.4f}, "
            f"angles {self.min_angle:.2f}..{self.max_angle:.2f} deg, area share "
            f"A {100 * c['A']:.1f}% B {100 * c['B']:.1f}% C {100 * c['C']:.1f}%"
        )


#: triangles per chunk in :func:`summary`, which bounds its temporary memory
SUMMARY_CHUNK = 1 << 18


def summary(mesh_or_xyz) -> Summary:
    """Quality summary of a :class:`~tripart.TriMesh` or of triangles ``(m, 3, d)``.

    Count, mean and minimum ``eta``, minimum and maximum angle (degrees), and
    the share of the area in each class. Computed in chunks of
    ``SUMMARY_CHUNK`` triangles, so the temporaries stay small on big meshes.
    """
    if hasattr(mesh_or_xyz, "triangles"):
        points, tris = mesh_or_xyz.points, mesh_or_xyz.triangles
        m = len(tris)

        def chunk(lo: int, hi: int) -> np.ndarray:
            return np.take(points, tris[lo:hi], axis=0)
    else:
        xyz_all = np.asarray(mesh_or_xyz, dtype=float)
        m = len(xyz_all)

        def chunk(lo: int, hi: int) -> np.ndarray:
            return xyz_all[lo:hi]

    if m == 0:
        raise ValueError("cannot summarise an empty mesh (no triangles)")
    eta_sum, eta_min, ang_min, ang_max = 0.0, np.inf, np.inf, -np.inf
    class_area = dict.fromkeys(CLASS_BOUNDS, 0.0)
    for lo in range(0, m, SUMMARY_CHUNK):  # chunks of triangles, each vectorized
        xyz = chunk(lo, min(lo + SUMMARY_CHUNK, m))
        e, ang, area = eta(xyz), angles_deg(xyz), areas(xyz)
        eta_sum += float(e.sum())
        eta_min = min(eta_min, float(e.min()))
        ang_min, ang_max = min(ang_min, float(ang.min())), max(ang_max, float(ang.max()))
        cls = quality_class(e)
        for k in class_area:
            class_area[k] += float(area[cls == k].sum())
    total = sum(class_area.values())
    return Summary(
        triangles=int(m),
        mean_eta=eta_sum / m,
        min_eta=eta_min,
        min_angle=ang_min,
        max_angle=ang_max,
        class_area={k: (v / total if total > 0 else 0.0) for k, v in class_area.items()},
    )
