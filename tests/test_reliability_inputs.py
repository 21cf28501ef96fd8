"""Bad input fails in bounded time with one line: huge level counts, truncated files of
every format, a Dask cluster without workers, stale temporaries (issue: nothing hangs)."""

from __future__ import annotations

import os
import signal
import warnings
from pathlib import Path

import numpy as np
import pytest

import tripart
from tripart import io
from tripart.cli import main
from tripart.refinement.uniform import MAX_PREDICTED, predicted_triangles


class Hang(Exception):
    pass


@pytest.fixture
def hang_guard():
    """Raise :class:`Hang` in the test if a call runs past ``seconds`` (a hang detector,
    not a speed test: the bound is a hundred times what the call needs)."""

    def alarm(*_):
        raise Hang

    old = signal.signal(signal.SIGALRM, alarm)

    def arm(seconds: float) -> None:
        signal.setitimer(signal.ITIMER_REAL, seconds)

    yield arm
    signal.setitimer(signal.ITIMER_REAL, 0)
    signal.signal(signal.SIGALRM, old)


def test_predicted_triangles_is_closed_form_and_saturates():
    sq = tripart.examples.example("square")
    assert predicted_triangles(sq, "7t-le", 3) == 128 * 7**3
    assert predicted_triangles(sq, "4t-le", 0) == 128
    for levels in (20, 10**8, 10**22):  # 128 * 7**20 > 2**63 already
        assert predicted_triangles(sq, "7t-le", levels) == MAX_PREDICTED


@pytest.mark.parametrize("levels", ["100000000", "9999999999999999999999"])
def test_huge_level_counts_are_refused_at_once(levels, tmp_path, capsys, hang_guard):
    out = tmp_path / "x.vtu"
    for extra in ([], ["--max-triangles", "99999999999999999999999"]):
        hang_guard(30)
        code = main(["refine", "--example", "square", "-o", str(out), "--levels", levels, *extra])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 1
        assert err[-1].startswith("tripart refine: error: the output would have")
        assert not out.exists()


def _truncations(path: Path, n: int = 12):
    data = path.read_bytes()
    for k in range(1, n):
        yield data[: len(data) * k // n]


WRITABLE_2D = [f for f in io.writer_names() if f not in ("exodus", "flac3d", "tetgen")]


@pytest.mark.parametrize("fmt", WRITABLE_2D)
def test_a_truncated_file_of_every_format_is_one_error(fmt, tmp_path, hang_guard):
    """meshio's readers of some formats loop for ever at the end of a truncated file;
    every format, cut at eleven points, must give a ValueError (or read a smaller mesh)."""
    mesh = tripart.TriMesh([[0, 0], [1, 0], [0, 1], [1, 1]], [[0, 1, 2], [1, 3, 2]])
    full = tmp_path / "full"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        written = io.write_files(mesh, full, file_format=fmt)
        for i, cut in enumerate(_truncations(Path(written.path))):
            bad = tmp_path / f"cut{i}{Path(written.path).suffix}"
            bad.write_bytes(cut)
            hang_guard(20)
            try:
                io.read(bad, file_format=fmt)
            except ValueError as exc:
                assert "\n" not in str(exc), str(exc)
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)


def test_truncated_off_from_the_cli(tmp_path, capsys, hang_guard):
    bad = tmp_path / "t.off"
    bad.write_bytes(b"OFF\n# Crea")
    hang_guard(30)
    assert main(["refine", str(bad), "-o", str(tmp_path / "o.vtu")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "ends before the mesh does" in err[0]
    assert not (tmp_path / "o.vtu").exists()


def test_end_guard_lets_readers_that_stop_at_the_end_through(tmp_path):
    from tripart.io.reading import _EndGuard

    f = tmp_path / "a.txt"
    f.write_text("one\ntwo\n")
    with open(f) as raw:
        g = _EndGuard(raw)
        assert [g.readline() for _ in range(3)] == ["one\n", "two\n", ""]
        assert g.tell() == 8 and g.read() == ""
    with open(f) as raw, pytest.raises(EOFError, match="truncated"):
        g = _EndGuard(raw)
        while True:  # a reader that never stops at the end
            g.readline()


def test_dask_cluster_without_workers_fails_and_cleans_up(tmp_path, monkeypatch, hang_guard):
    distributed = pytest.importorskip("distributed")
    from tripart.refinement.blocks import distributed as blocks_dask

    monkeypatch.setattr(blocks_dask, "NO_WORKER_TIMEOUT", 1.5)
    out = tmp_path / "out.pvtu"
    out.write_text("old output")
    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cl:
        with distributed.Client(cl) as client:
            hang_guard(60)  # before the fix it waited for ever
            with pytest.raises(blocks_dask.ClusterError, match="no worker for 1.5 s"):
                tripart.refine_blocks(tripart.examples.example("square"), "7t-le", 1, 4, out,
                                      client=client)  # fmt: skip
    assert out.read_text() == "old output"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.pvtu"]


def test_a_killed_worker_is_one_line():
    distributed = pytest.importorskip("distributed")
    from tripart.refinement.blocks.distributed import ClusterError, _dask_result

    class Future:
        def result(self):
            worker = type("Worker", (), {"address": "tcp://127.0.0.1:5"})()
            raise distributed.KilledWorker("run_piece-1", worker, 3)

    with pytest.raises(ClusterError, match="KilledWorker") as info:
        _dask_result(Future())
    assert "\n" not in str(info.value)


def _dead_pid() -> int:
    import subprocess
    import sys

    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid  # gone (its pid may be reused later, then it is merely kept)


def test_stale_temporaries_of_killed_runs_are_removed(tmp_path):
    from tripart.io import atomic

    host = atomic.temp_prefix().split("-")[2]
    dead = _dead_pid()
    stale_file = tmp_path / f".tripart-{dead}-{host}-abc.h5"
    stale_dir = tmp_path / f".tripart-{dead}-{host}-out.xyz.tmp"
    live = tmp_path / f".tripart-{os.getppid()}-{host}-abc.h5"  # a live process's
    other_host = tmp_path / f".tripart-{dead}-{'0' * 8 if host != '0' * 8 else '1' * 8}-x.vtu"
    old_style = tmp_path / ".tripart-abcdefgh.vtu"  # no owner in the name: never touched
    for f in (stale_file, live, other_host, old_style):
        f.write_bytes(b"x")
    stale_dir.mkdir()
    (stale_dir / "out_0000.vtu").write_bytes(b"x")
    io.write(tripart.examples.example("square"), tmp_path / "a.vtu")
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == sorted(["a.vtu", live.name, other_host.name, old_style.name])
    stale_file.write_bytes(b"x")
    tripart.refine_blocks(tripart.examples.example("square"), "7t-le", 1, 2, tmp_path / "b.pvtu")
    assert not stale_file.exists() and (tmp_path / "b.pvtu").is_file()


def test_compression_with_an_empty_level_is_refused():
    from tripart.io.vtu import parse_compression

    assert parse_compression("zlib") == ("zlib", 1) and parse_compression("zlib:6") == ("zlib", 6)
    for bad in ("zlib:", "lzma:", "none:", "zlib:x", "zlib:10"):
        with pytest.raises(ValueError, match="compression"):
            parse_compression(bad)


def test_a_malformed_scheduler_address_is_one_line(tmp_path, capfd):
    pytest.importorskip("distributed")
    code = main(["refine", "--example", "square", "-o", str(tmp_path / "x.pvtu"), "--blocks", "2",
                 "--scheduler", "::::"])  # fmt: skip
    err = capfd.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1 and "invalid address '::::'" in err[0], err


def test_a_short_write_on_a_full_disk_names_the_error(full_disk, capsys):
    for name in ("o.msh", "o.vtk", "o.stl"):
        code = main(["refine", "--example", "disk", "-l", "3", "-o", str(full_disk / name)])
        err = [e for e in capsys.readouterr().err.strip().splitlines() if "warning" not in e]
        assert code == 1 and len(err) == 1, err
        assert "Errno" not in err[0] and "No space left on device" in err[0], err
        assert list(full_disk.iterdir()) == []


def test_sigterm_while_the_command_starts_is_one_line(tmp_path):
    """The handlers are installed before the subcommands are imported: a SIGTERM during
    the start-up gives 128 + 15 and one line. (Only a signal before Python itself has
    started tripart, when nothing was printed, may still end the process by the signal.)"""
    import subprocess
    import sys
    import time

    src = Path(__file__).resolve().parents[1] / "src"
    env = {**os.environ, "PYTHONPATH": str(src)}
    codes = []
    for delay in (0.2, 0.4, 0.8):
        proc = subprocess.Popen(
            [sys.executable, "-m", "tripart", "refine", "--example", "disk", "--levels", "5",
             "-o", str(tmp_path / "o.vtu")], stderr=subprocess.PIPE, text=True, env=env,
        )  # fmt: skip
        time.sleep(delay)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
        codes.append(proc.returncode)
        if proc.returncode == -signal.SIGTERM:
            assert err == "", (delay, err)  # before tripart's code ran
            continue
        assert proc.returncode in (0, 128 + signal.SIGTERM), (delay, proc.returncode, err)
        if proc.returncode:
            assert "Traceback" not in err and err.strip().splitlines()[-1].endswith(
                "stopped by SIGTERM"), err  # fmt: skip
    assert 128 + signal.SIGTERM in codes


def test_a_cut_wkt_of_a_real_mesh_is_refused_at_once(tmp_path, hang_guard):
    """meshio's WKT pattern backtracks exponentially on a text it does not match (11
    triangles cut at 11/12 took 3 s; 50 would not end): the cut is refused before it."""
    g = np.arange(6) / 4  # coordinates meshio's float pattern reads (no exponent)
    x, y = np.meshgrid(g, g)
    q = (np.arange(5)[:, None] * 6 + np.arange(5)).ravel()
    tri = np.concatenate([np.c_[q, q + 1, q + 7], np.c_[q, q + 7, q + 6]])
    mesh = tripart.TriMesh(np.c_[x.ravel(), y.ravel()], tri)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        path = Path(io.write_files(mesh, tmp_path / "a.wkt").path)
    assert io.read(path).n_triangles == mesh.n_triangles  # the whole file reads
    data = path.read_bytes()
    bad = tmp_path / "cut.wkt"
    bad.write_bytes(data[: len(data) * 11 // 12])
    hang_guard(20)
    try:
        with pytest.raises(ValueError, match="parentheses do not close"):
            io.read(bad)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
