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


def summary(mesh_or_xyz) -> Summary:
    """Quality summary of a :class:`~tripart.TriMesh` or of triangles ``(m, 3, d)``.

    Count, mean and minimum ``eta``, minimum and maximum angle (degrees), and
    the share of the area in each class.
    """
    xyz = mesh_or_xyz.xyz if hasattr(mesh_or_xyz, "xyz") else np.asarray(mesh_or_xyz, float)
    if len(xyz) == 0:
        raise ValueError("cannot summarise an empty mesh (no triangles)")
    e = eta(xyz)
    ang = angles_deg(xyz)
    return Summary(
        triangles=int(len(xyz)),
        mean_eta=float(e.mean()),
        min_eta=float(e.min()),
        min_angle=float(ang.min()),
        max_angle=float(ang.max()),
        class_area=class_area_shares(e, areas(xyz)),
    )
