"""The cost section's rule (slope of log time per triangle against log N) on synthetic
numbers, and the measurement's structure on a fake clock: no test here reads a clock."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tripart.examples import example
from tripart.paper import complexity as pc
from tripart.partitions.registry import _D7
from tripart.refinement.labelling import label

N = np.array([8526.0, 59682.0, 417774.0])


def _rounds(per, noise=0.0, rounds=5, seed=0):
    rng = np.random.default_rng(seed)
    return np.asarray(per) * np.exp(noise * rng.standard_normal((rounds, len(per))))


def test_log_n_slope_is_the_slope_of_log_log_n():
    n = np.array([100.0, 10000.0])  # two points: the slope by hand
    want = (np.log(np.log(1e4)) - np.log(np.log(100))) / (np.log(1e4) - np.log(100))
    assert pc.log_n_slope(n) == pytest.approx(want)
    assert 0 < pc.log_n_slope(N) < 0.2


@pytest.mark.parametrize(
    ("per", "cls"),
    [(2e-7 * np.ones(3), "flat"),
     (1e-8 * np.log(N), "log"),
     (1e-9 * N**0.5, "faster"),
     (1e-7 + 1e-3 / N, "falls")],
)  # fmt: skip
def test_trend_classifies_known_costs(per, cls):
    t = pc.trend(N, _rounds(per, noise=0.005))
    assert t["class"] == cls and t["agree"] == 1
    assert min(t["round_slopes"]) <= t["slope"] <= max(t["round_slopes"])


def test_noisy_rounds_are_unsettled():
    per = np.array([[1.0, 1.0, 1.0], [1.0, 2.0, 4.0], [4.0, 2.0, 1.0], [1.0, 1.5, 1.0],
                    [1.0, 0.4, 0.2]]) * 1e-7  # fmt: skip
    t = pc.trend(N, per)
    assert t["class"] == "unsettled" and t["agree"] < pc.AGREE


def test_trend_fits_only_the_largest_sizes():
    n = np.array([10.0, 100.0, *N])
    per = np.array([1e-4, 1e-5, 1e-7, 1e-7, 1e-7])[None, :].repeat(3, axis=0)
    assert pc.trend(n, per)["class"] == "flat"  # the two small sizes are left out
    assert pc.trend(n[:3], per[:, :3])["class"] == "falls"


def _measure(le, d):
    seconds = {"7t-le": _rounds(le * N), "7t-d": _rounds(d * N)}
    seconds[pc.FLIPS] = seconds[pc.THREAD] = _rounds(0.1 * d * N)
    return {"triangles": N.tolist(), "seconds": seconds}


def test_verdict_follows_the_classes():
    flat, log = 1e-7 * np.ones(3), 1e-8 * np.log(N)
    assert pc.verdict(pc.summary(_measure(flat, 3 * flat)))[0] == "holds in part"
    assert pc.verdict(pc.summary(_measure(flat, 3 * log)))[0] == "holds"
    assert pc.verdict(pc.summary(_measure(flat, flat / 2)))[0] == "does not hold"  # not cheaper
    assert pc.verdict(pc.summary(_measure(1e-9 * N**0.5, 3 * flat)))[0] == "does not hold"
    s = pc.summary(_measure(flat, 3 * flat))
    assert s["ratio"]["median"] == pytest.approx([3, 3, 3])
    s["7t-d"]["trend"]["class"] = "unsettled"
    assert pc.verdict(s)[0] == "not checked"


def test_best_repeats_until_the_total_and_keeps_the_least():
    calls, times = [], iter([0.0, 0.005, 0.005, 0.015, 0.015, 0.025])  # 0.005, 0.010, 0.010
    assert pc.best(lambda: calls.append(1), lambda: next(times), total=0.02) == \
        pytest.approx(0.005)  # fmt: skip
    assert len(calls) == 3  # 0.015 after two calls is below the total, 0.025 is not


def test_measure_on_a_fake_clock():
    ticks = itertools.count()
    def clock():  # every reading 0.01 s after the last
        return next(ticks) * 0.01

    m = pc.measure(example("pentagon"), 3, 2, clock=clock, thread_clock=clock)
    assert m["inputs"] == [12, 84, 588] and m["triangles"] == [84, 588, 4116]
    for s in pc.SERIES:  # every call takes one tick: the least of the repeats is one tick
        assert np.array(m["seconds"][s]).shape == (2, 3)
        assert np.allclose(m["seconds"][s], 0.01)
    for mesh, sweeps in zip(pc.inputs(example("pentagon"), 3), m["flips"], strict=True):
        state = _D7.select(label(mesh).sq)
        # the first sweep flips exactly the triangles whose 7T-LE is not Delaunay
        assert sweeps[0] == int((state != 0).sum()) and sweeps[-1] == 0


def test_the_guide_states_the_counted_flips_and_the_log_n_slope():
    from pathlib import Path

    from tripart.paper.report import stretched_delaunay

    guide = " ".join((Path(__file__).parent.parent / "docs/guide/paper.md").read_text().split())
    ins = pc.inputs(stretched_delaunay(), 3)
    per = []
    for mesh in ins:
        sweeps: list[int] = []
        _D7.select(label(mesh).sq, flips=sweeps)
        per.append(sum(sweeps) / mesh.n_triangles)
        assert sum(x > 0 for x in sweeps) == 2  # "two sweeps flip at each level"
    assert ", ".join(f"{x:.2f}" for x in per[:2]) + f" and {per[2]:.2f} flips" in guide
    n = [7 * m.n_triangles for m in ins]
    assert f"N = {n[0]:,}, {n[1]:,} and {n[2]:,} output" in guide
    assert f"over the same N ({pc.log_n_slope(n):.3f} here)" in guide


def test_the_figure_draws_every_series_on_log_axes():
    m = _measure(1e-7 * np.ones(3), 3e-7 * np.ones(3))
    fig = pc._plot(m, pc.summary(m))
    fig.draw_without_rendering()
    (ax,) = fig.axes
    assert ax.get_xscale() == ax.get_yscale() == "log"
    labels = ax.get_legend_handles_labels()[1]
    assert [lab.split(":")[0] for lab in labels[1:]] == list(pc.SERIES)
    assert labels[0].startswith("proportional to log N")
    assert all(line.get_xdata().tolist() == N.tolist() for line in ax.get_lines()[:1])
