"""Distributed sweeps: two local processes on 127.0.0.1 (CPU, one device each) equal one process;
a killed process loses only its unfinished chunk and --resume completes the sweep; a coordinator
that cannot be reached is one line after a bounded wait; part files are validated when merged."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from flexgps import cli
from flexgps.io import sweep_csv, sweep_folder, sweep_merge
from flexgps.planning import _distributed

#: A tiny sweep: 3 C1 × 2 seeds = 6 members, 3 per process, 2 members per compiled call.
TINY = ["--c1", "0,0.5,1", "--seeds", "2", "--generations", "10", "--points", "5", "--chunk", "2"]
#: Each process: one CPU device, the float64 default, no figures, no progress.
COMMON = ["--cpu-devices", "1", "--no-figures", "-q"]


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def env(tmp_path):
    return {
        **os.environ,
        "JAX_PLATFORMS": "cpu",
        "FLEXGPS_CACHE_DIR": str(tmp_path / "cache"),  # shared: the second compile is a load
        "FLEXGPS_HEARTBEAT_S": "3",  # a killed process is noticed after 3 s
    }


def start(tmp_path, out, port, pid, sweep=TINY, n=2):
    argv = [sys.executable, "-m", "flexgps", "sweep", "paper-line", *sweep, *COMMON]
    argv += ["--out", str(out), "--distributed", "--coordinator", f"127.0.0.1:{port}"]
    argv += ["--num-processes", str(n), "--process-id", str(pid), "--timeout", "30"]
    return subprocess.Popen(
        argv, env=env(tmp_path), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def finish(proc, timeout=180):
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        pytest.fail(f"process did not finish in {timeout} s: {err[-2000:]}")
    return proc.returncode, out, err


def single(tmp_path, out, sweep=TINY, extra=()):
    """The same sweep in one process (a subprocess: one CPU device, as each distributed one)."""
    argv = [sys.executable, "-m", "flexgps", "sweep", "paper-line", *sweep, *COMMON]
    proc = subprocess.run(
        [*argv, "--out", str(out), *extra],
        env=env(tmp_path),
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]


def test_two_processes_write_the_single_process_sweep(tmp_path):
    port = free_port()
    procs = [start(tmp_path, tmp_path / "two", port, pid) for pid in (0, 1)]
    results = [finish(p) for p in procs]
    for rc, _, err in results:
        assert rc == 0, err[-2000:]
    assert results[0][1].strip() == str(tmp_path / "two" / "sweep.csv")
    single(tmp_path, tmp_path / "one")
    # Bit-identical: each member runs the same executable (same chunk shape, one device per
    # process), and vmapped members never mix; rows are merged in the sweep's member order.
    two, one = (tmp_path / d / "sweep.csv" for d in ("two", "one"))
    assert two.read_bytes() == one.read_bytes()
    assert len(sweep_csv.load(two).rows) == 6
    assert not (tmp_path / "two" / sweep_merge.PARTS).exists()  # every part was merged


def test_what_native_code_prints_on_stdout_goes_to_stderr_in_a_distributed_sweep():
    """Gloo (jax.distributed's CPU collectives) prints ``[Gloo] Rank 0 is connected ...`` from C
    to fd 1: CI once saw it before the sweep.csv path on stdout. In a fresh process (real file
    descriptors): C's printf inside the context lands on stderr, Python's print on stdout."""
    code = (
        "import ctypes\n"
        "from flexgps.cli._sweep_distributed import _native_stdout_on_stderr\n"
        "libc = ctypes.CDLL(None)\n"
        "with _native_stdout_on_stderr():\n"
        "    libc.printf(b'[Gloo] native line\\n')\n"
        "    print('sweep.csv')\n"
        "print('after')\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.splitlines() == ["sweep.csv", "after"]
    assert "[Gloo] native line" in proc.stderr


def test_a_killed_process_loses_only_its_chunk_and_resume_completes(tmp_path):
    sweep = ["--c1", "0:1:6", "--seeds", "2", "--generations", "40", "--points", "9"]
    sweep += ["--chunk", "1"]  # 12 members, 6 per process, one part file per member
    out, port = tmp_path / "sw", free_port()
    procs = [start(tmp_path, out, port, pid, sweep) for pid in (0, 1)]
    deadline = time.monotonic() + 120
    while not list((out / sweep_merge.PARTS).glob("p00001-*")):  # process 1's first chunk
        assert time.monotonic() < deadline and procs[1].poll() is None, procs[1].stderr.read()
        time.sleep(0.02)
    procs[1].send_signal(signal.SIGKILL)  # mid-sweep: its next chunks are lost
    finish(procs[1])
    rc, _, err = finish(procs[0])
    assert rc == 1, err[-2000:]
    (line,) = [x for x in err.splitlines() if x.startswith("flexgps: error")]
    assert "process 1 (it stopped sending heartbeats) stopped before finishing" in line
    assert "rerun the same command with --resume" in line
    kept = sweep_csv.load(out / "sweep.csv").members()
    assert 7 <= len(kept) < 12  # process 0's 6 and at least process 1's first chunk
    single(tmp_path, out, sweep, ["--resume"])
    single(tmp_path, tmp_path / "ref", sweep)
    # The same rows, bit for bit, each once (the resumed ones come last, as any resume's do).
    rows, ref = ((d / "sweep.csv").read_text().splitlines() for d in (out, tmp_path / "ref"))
    assert len(rows) == len(set(rows)) == 13 and sorted(rows) == sorted(ref)


def test_an_unreachable_coordinator_is_one_line_after_the_timeout(tmp_path):
    argv = [sys.executable, "-m", "flexgps", "sweep", "paper-line", *TINY, *COMMON]
    argv += ["--out", str(tmp_path / "sw"), "--distributed", "--coordinator"]
    argv += [f"127.0.0.1:{free_port()}", "--num-processes", "2", "--process-id", "1"]
    t0 = time.monotonic()
    proc = subprocess.run(
        [*argv, "--timeout", "1"], env=env(tmp_path), capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == cli.EXIT_BAD_INPUT
    assert proc.stderr.splitlines() == [
        f"flexgps: error: cannot reach the sweep's coordinator at {argv[-5]} within 1 s "
        "(Connection refused): start process 0 first, check the address and port, or raise "
        "--timeout"
    ]
    assert time.monotonic() - t0 < 30
    assert not (tmp_path / "sw").exists()


@pytest.mark.parametrize(
    "extra, message",
    [
        (
            ["--coordinator", "0.0.0.0:1234", "--num-processes", "2", "--process-id", "0"],
            "names no host: the coordinator listens only on the address given",
        ),
        (
            ["--coordinator", "[::]:1234", "--num-processes", "2", "--process-id", "0"],
            "names no host",
        ),
        (
            ["--coordinator", "127.0.0.1", "--num-processes", "2", "--process-id", "0"],
            "--coordinator must be HOST:PORT",
        ),
        (["--coordinator", "127.0.0.1:1234", "--num-processes", "2"], "missing --process-id"),
        (
            ["--coordinator", "127.0.0.1:1234", "--num-processes", "2", "--process-id", "2"],
            "--process-id must be an integer in [0, 2), got 2",
        ),
    ],
)
def test_bad_cluster_options_are_one_line_before_any_connection(tmp_path, capsys, extra, message):
    argv = ["sweep", "paper-line", *TINY, "--out", str(tmp_path / "sw"), "--distributed", *extra]
    assert cli.main(argv) == cli.EXIT_BAD_INPUT
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("flexgps: error: ") and message in line, line
    assert not _distributed_started()


def _distributed_started() -> bool:
    from jax._src import distributed

    return distributed.global_state.client is not None


def test_cluster_options_without_distributed_are_refused(tmp_path, capsys):
    argv = ["sweep", "paper-line", *TINY, "--out", str(tmp_path / "sw"), "--process-id", "1"]
    assert cli.main(argv) == cli.EXIT_BAD_INPUT
    assert "--process-id belong to a --distributed sweep" in capsys.readouterr().err


def test_share_splits_every_member_once():
    pending = list(range(11))
    shares = [_distributed.share(pending, p, 3) for p in range(3)]
    assert sorted(sum(shares, [])) == pending and [len(s) for s in shares] == [4, 4, 3]


def test_parts_are_validated_deduplicated_and_merged_in_member_order(tmp_path, capsys):
    out = tmp_path / "sw"
    argv = ["sweep", "paper-line", "--c1", "0,1", "--seeds", "2", "--generations", "5"]
    argv += ["--points", "5", "--no-cache", "--no-figures", "-q", "--out", str(out)]
    assert cli.main(argv) == 0
    whole = (out / "sweep.csv").read_bytes()
    lines = whole.decode().splitlines()
    (out / "sweep.csv").write_text("\n".join(lines[:2]) + "\n")  # one row kept
    parts = out / sweep_merge.PARTS
    parts.mkdir()
    (parts / "p00001-r-000000.csv").write_text("\n".join([lines[0], lines[4], lines[3]]) + "\n")
    foreign = lines[2].split(",")
    foreign[2] = "7"  # a seed that is not in the grid: rejected like a resumed row
    (parts / "p00002-r-000000.csv").write_text(
        "\n".join([lines[0], lines[1], ",".join(foreign), lines[2]]) + "\n"
    )
    (parts / "p00003-r-000000.csv").write_text("not,a,sweep\n")
    manifest = sweep_folder.read_manifest(out)
    keys = [(0.0, 0), (0.0, 1), (1.0, 0), (1.0, 1)]
    merged = sweep_merge.merge(
        out, sweep_folder.accepts(manifest), order=dict((k, i) for i, k in enumerate(keys))
    )
    assert merged.added == 3 and merged.repeats == 1  # lines[1] was already in sweep.csv
    assert any("seed 7 is not in the grid" in n for n in merged.notes)
    assert any("p00003-r-000000.rejected" in n for n in merged.notes)
    assert (out / "sweep.csv").read_bytes() == whole  # member order, nothing twice
    assert [p.name for p in parts.iterdir()] == ["p00003-r-000000.rejected"]
