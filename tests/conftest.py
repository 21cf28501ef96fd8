"""Shared test configuration: Hypothesis profiles and a headless matplotlib.

Profiles: ``ci`` (default: moderate example counts, no deadline, so the suite stays
fast and never flakes on a loaded machine), ``dev`` (a quick pass) and ``thorough``
(many examples, for an occasional deep run). Pick one with ``HYPOTHESIS_PROFILE``.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from hypothesis import HealthCheck, settings

os.environ.setdefault("MPLBACKEND", "Agg")
sys.path.insert(0, str(Path(__file__).parent))  # the helper module ``meshes``

settings.register_profile(
    "ci", max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile("dev", max_examples=10, deadline=None)
settings.register_profile("thorough", max_examples=1000, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
