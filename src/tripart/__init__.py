"""tripart: longest-edge and self-similar partitions of triangles and triangle meshes."""

from .mesh import TriMesh
from .partitions import CONFORMING, SCHEMES, Scheme, get_scheme, partition
from .refine import RefineResult, refine

__all__ = [
    "CONFORMING",
    "SCHEMES",
    "RefineResult",
    "Scheme",
    "TriMesh",
    "get_scheme",
    "partition",
    "refine",
]
__version__ = "0.1.0"
