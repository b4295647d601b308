"""``flexgps sweep --distributed``: one sweep folder, N processes, one ``sweep.csv`` at the end.

Process 0 holds the folder's lock, checks or writes the manifest, merges what earlier runs left
(``sweep.csv`` and part files), and then tells the others through the coordinator that the folder
is ready. Every process lists the pending members the same way (from the same ``sweep.csv``; a
digest of the list proves it), plans its share (:func:`flexgps.planning._distributed.share`) on
its own devices and writes each finished chunk as an atomic part file. Process 0 then waits until
every other process has reported its end or stopped sending heartbeats, merges the part files
(validated like resumed rows) into ``sweep.csv`` and writes ``sweep.json`` and ``pareto.png``.
A process that dies loses its unfinished chunk only; ``--resume`` runs what is missing.
"""

from __future__ import annotations

import contextlib
import ctypes
import datetime
import hashlib
import json
import os
import secrets
import sys
import time
from pathlib import Path

from flexgps.cli._commands import progress
from flexgps.cli._sweep import announce, finish, merge_parts, open_folder, progress_bar, sweep_setup

#: Exit status of process 0 when another process stopped before finishing its members.
EXIT_INCOMPLETE = 1
#: Seconds between process 0's checks on the others once its own share is done.
POLL_S = 0.25


def _digest(keys) -> str:
    return hashlib.sha256(json.dumps(keys).encode("ascii")).hexdigest()


def _one_line(err: BaseException) -> str:
    text = str(err) or type(err).__name__
    return text.splitlines()[0]


@contextlib.contextmanager
def _native_stdout_on_stderr():
    """Send what native code writes to file descriptor 1 to stderr; Python's stdout stays stdout.

    Gloo, the CPU collectives under ``jax.distributed``, prints its connection lines
    (``[Gloo] Rank 0 is connected to 1 peer ranks ...``) from C++ straight to fd 1, where they
    mixed with the one line a sweep prints on stdout, the ``sweep.csv`` path (seen in CI). When
    ``sys.stdout`` is fd 1 it is re-opened on a copy of the real stdout for the duration; any other
    ``sys.stdout`` (a capture, a notebook) is left as it is.
    """
    try:
        real = os.dup(1)
    except OSError:  # no fd 1 at all: nothing native can write there either
        yield
        return
    try:
        python_is_fd1 = sys.stdout is not None and sys.stdout.fileno() == 1
    except (AttributeError, OSError, ValueError):  # io.UnsupportedOperation is an OSError
        python_is_fd1 = False
    if sys.stdout is not None:
        sys.stdout.flush()
    os.dup2(2, 1)
    try:
        if python_is_fd1:
            with os.fdopen(os.dup(real), "w", buffering=1) as out, contextlib.redirect_stdout(out):
                yield
        else:
            yield
    finally:
        _flush_c_stdio()  # C's stdout is block-buffered on a pipe: write it out while on stderr
        os.dup2(real, 1)
        os.close(real)


def _flush_c_stdio() -> None:
    """``fflush(NULL)``: every C stdio stream's buffer out to its file descriptor now."""
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # no C library to ask (not POSIX): nothing buffered there
        pass


def run_distributed(args, overrides: dict) -> int:
    """One process of a distributed sweep (all processes run the same command line)."""
    from flexgps.planning import _distributed

    with _native_stdout_on_stderr():
        cluster = _distributed.initialize(
            args.coordinator, args.num_processes, args.process_id, timeout_s=args.timeout
        )
        out = Path(args.out)
        if cluster.process_id == 0:
            return _coordinate(args, overrides, cluster, out)
        return _follow(args, overrides, cluster, out)


def _coordinate(args, overrides, cluster, out: Path) -> int:
    from flexgps.io import lock, sweep_csv

    started = False
    try:
        scenario, c1, seeds, grid = sweep_setup(args, overrides)
        with lock.folder_lock(out):
            manifest, names, keys, done = open_folder(args, out, scenario, c1, seeds, grid)
            pending = [k for k in keys if k not in done]
            run = datetime.datetime.now(datetime.UTC).strftime("%Y%m%dT%H%M%S")
            run = f"{run}-{secrets.token_hex(3)}"
            cluster.send(
                "start",
                {"ok": True, "run": run, "hash": manifest["hash"], "digest": _digest(pending)},
            )
            started = True
            announce(
                args,
                scenario,
                c1,
                seeds,
                grid,
                len(keys),
                len(pending),
                0,
                f" on {cluster.num_processes} processes",
            )
            t0 = time.perf_counter()
            result = _run_share(args, cluster, out, run, scenario, (c1, seeds, grid), pending)
            failed = _wait_for_others(args, cluster)
            merged = merge_parts(out, manifest, names, keys)  # validated like resumed rows
            for line in merged.notes:
                print(f"flexgps: warning: {line}", file=sys.stderr)
            wall = time.perf_counter() - t0
            finish(
                args,
                out,
                scenario,
                manifest,
                (c1, seeds, grid),
                result,
                wall,
                cluster.num_processes,
            )
            held = sweep_csv.load(out / "sweep.csv", names=names).members()
    except BaseException as err:
        if not started:  # the others are waiting for word: tell them, then fail here too
            cluster.send("start", {"ok": False, "error": _one_line(err)})
        raise
    missing = sum(k not in held for k in pending)
    if missing:
        who = ", ".join(f"process {p} ({why})" for p, why in failed.items()) or "a process"
        print(
            f"flexgps: error: {who} stopped before finishing: {missing} of {len(pending)} members "
            "are missing; rerun the same command with --resume to complete the sweep",
            file=sys.stderr,
        )
        return EXIT_INCOMPLETE
    return 0


def _follow(args, overrides, cluster, out: Path) -> int:
    from flexgps.io import sweep_csv, sweep_folder
    from flexgps.planning._sweep import member_key, members

    p = cluster.process_id
    try:
        scenario, c1, seeds, grid = sweep_setup(args, overrides)
        start = cluster.receive("start", timeout_s=args.timeout + 120)
        if not start["ok"]:
            raise ValueError(f"process 0 refused the sweep: {start['error']}")
        manifest = sweep_folder.read_manifest(out)
        if manifest is None or manifest["hash"] != start["hash"]:
            raise ValueError(
                f"process {p} does not see process 0's sweep folder at {out}: "
                "--out must be one folder that every process shares"
            )
        sweep_folder.check_same(out, manifest, scenario, grid)
        names = sweep_csv.columns(tuple(grid))
        done = sweep_csv.load(out / "sweep.csv", names=names).members()
        pending = [k for k in (member_key(m) for m in members(c1, seeds, grid)) if k not in done]
        if _digest(pending) != start["digest"]:
            raise ValueError(
                f"process {p} sees other rows in {out / 'sweep.csv'} than process 0: "
                "--out must be one folder that every process shares"
            )
        progress(
            args,
            f"flexgps: process {p} of {cluster.num_processes}: "
            f"{len(pending[p :: cluster.num_processes])} members to run",
        )
        _run_share(args, cluster, out, start["run"], scenario, (c1, seeds, grid), pending)
    except BaseException as err:
        cluster.send(f"end/{p}", {"ok": False, "error": _one_line(err)})
        raise
    cluster.send(f"end/{p}", {"ok": True})
    return 0


def _run_share(args, cluster, out: Path, run: str, scenario, axes, pending):
    """Plan this process's share of ``pending`` (member keys), one part file per chunk."""
    from flexgps import planning
    from flexgps.io import sweep_merge
    from flexgps.planning import _distributed

    mine = set(_distributed.share(pending, cluster.process_id, cluster.num_processes))
    c1, seeds, grid = axes
    bar = progress_bar(len(mine), quiet=args.quiet)
    chunks = {"n": 0}

    def on_chunk(partial, done_count: int, _total: int):
        sweep_merge.write_part(out, run, cluster.process_id, chunks["n"], partial)
        chunks["n"] += 1
        bar.update(done_count - bar.n)

    skip = set(pending) - mine
    from flexgps.planning._sweep import member_key, members

    skip |= {member_key(m) for m in members(c1, seeds, grid)} - set(pending)
    try:
        return planning.sweep(
            scenario, c1=c1, seeds=seeds, chunk=args.chunk, grid=grid, skip=skip, on_chunk=on_chunk
        )
    finally:
        bar.close()


def _wait_for_others(args, cluster) -> dict[int, str]:
    """Wait until every other process has ended or died; ``{process: why}`` of those that failed."""
    waiting = set(range(1, cluster.num_processes))
    failed: dict[int, str] = {}
    told = False
    while waiting:
        alive = cluster.alive()
        for q in sorted(waiting):
            end = cluster.poll(f"end/{q}")
            if end is not None:
                waiting.discard(q)
                if not end["ok"]:
                    failed[q] = end["error"]
            elif q not in alive:
                waiting.discard(q)
                failed[q] = "it stopped sending heartbeats"
        if waiting and not told:
            progress(
                args, f"flexgps: waiting for process(es) {', '.join(map(str, sorted(waiting)))}"
            )
            told = True
        if waiting:
            time.sleep(POLL_S)
    return failed
