"""core/threads.py: the parts' results in order, nested calls, errors, forked children."""

import os
import threading

import pytest

from tripart.core.threads import blocks, run


def test_results_in_order_and_every_part_once():
    parts = blocks(1000, 7)
    seen = []
    out = run(lambda p: (seen.append(p.start), p.start)[1], parts, 3)
    assert out == [p.start for p in parts] and sorted(seen) == out


def test_a_run_inside_a_worker_runs_its_parts_in_turn():
    def inner(p):
        names = run(lambda q: threading.current_thread().name, blocks(10, 2), 2)
        return len(set(names))

    out = run(inner, blocks(10, 4), 4)  # no deadlock; the caller's own part may use the pool
    assert out[1:] == [1, 1, 1] and out[0] in (1, 2)


def test_an_error_in_a_part_propagates():
    def fail(p):
        if p.start > 0:
            raise ValueError("part")
        return 0

    with pytest.raises(ValueError, match="part"):
        run(fail, blocks(10, 3), 3)


@pytest.mark.skipif(not hasattr(os, "fork"), reason="fork")
def test_a_forked_child_gets_its_own_pool():
    run(lambda p: 0, blocks(10, 2), 2)  # the parent's pool exists
    pid = os.fork()
    if pid == 0:  # the child: its pool must work (exit code 0), or hang and be killed
        try:
            ok = run(lambda p: p.start, blocks(10, 2), 2) == [0, 5]
        finally:
            os._exit(0 if ok else 1)
    _, status = os.waitpid(pid, 0)
    assert os.WEXITSTATUS(status) == 0


@pytest.mark.parametrize("kind", ["random", "few values", "all equal", "sorted"])
def test_the_split_sort_is_the_sort(kind):
    import numpy as np

    from tripart.core.edges import SPLIT_MIN, sort_values

    rng = np.random.default_rng(1)
    n = SPLIT_MIN + 12345
    x = {"random": rng.integers(-(2**62), 2**62, n), "few values": rng.integers(0, 3, n),
         "all equal": np.full(n, 7), "sorted": np.arange(n)}[kind]  # fmt: skip
    want = np.sort(x)
    assert np.array_equal(sort_values(x.copy(), 2), want)
    assert np.array_equal(sort_values(x.copy(), 1), want)
