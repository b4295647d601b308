"""A sweep over several processes and hosts on JAX's multi-controller runtime (jax.distributed).

Each process plans its own share of the pending members on its own devices; processes never
exchange arrays (no cross-process collectives: a sweep's members are independent, so a collective
would only add a lock-step between processes, and one process's death would stall the others).
``jax.distributed`` is used for what it gives a sweep: the processes find each other, agree on
who is who (:func:`jax.process_index`), and pass a few short messages through the coordinator's
key-value store (the start signal, each process's end). Members are split by :func:`share`.

Trust: the coordinator service is unauthenticated. Process 0 binds it to the address given and
nowhere else (JAX's default is every interface, ``[::]:PORT``); a wildcard address is refused.
Run it on a trusted cluster network only.
"""

from __future__ import annotations

import dataclasses
import json
import os
import socket
import time
from typing import Any

#: Seconds after which a process that stopped sending heartbeats counts as dead (the environment
#: variable ``FLEXGPS_HEARTBEAT_S`` overrides it: how fast a dead process is noticed).
HEARTBEAT_S = int(os.environ.get("FLEXGPS_HEARTBEAT_S", "10"))
#: Seconds a finishing process waits for the others at JAX's shutdown.
SHUTDOWN_S = 10
#: Host names that would make the coordinator listen on every interface.
WILDCARDS = ("", "0.0.0.0", "::", "[::]", "*")


@dataclasses.dataclass(frozen=True)
class Cluster:
    """The processes of one sweep: this one's index, their count, and the coordinator.

    ``client`` is JAX's distributed runtime client (its key-value store); None for one process.
    """

    process_id: int = 0
    num_processes: int = 1
    coordinator: str | None = None
    client: Any = None

    def send(self, key: str, message: dict) -> None:
        """Publish ``message`` (JSON) under ``flexgps/KEY`` for the other processes."""
        if self.client is not None:
            self.client.key_value_set(f"flexgps/{key}", json.dumps(message))

    def receive(self, key: str, timeout_s: float) -> dict:
        """The message under ``flexgps/KEY``, waiting at most ``timeout_s`` (TimeoutError)."""
        try:
            text = self.client.blocking_key_value_get(f"flexgps/{key}", int(timeout_s * 1000))
        except Exception as err:  # jaxlib's runtime error: DEADLINE_EXCEEDED
            raise TimeoutError(
                f"process {self.process_id}: no word from process 0 within {timeout_s:g} s "
                f"({str(err).splitlines()[0]})"
            ) from None
        return json.loads(text)

    def poll(self, key: str) -> dict | None:
        """The message under ``flexgps/KEY`` if one was published, else None (no wait)."""
        try:
            return json.loads(self.client.key_value_try_get(f"flexgps/{key}"))
        except Exception:  # NOT_FOUND
            return None

    def alive(self) -> set[int]:
        """The processes the coordinator still hears from (a heartbeat within HEARTBEAT_S)."""
        return set(self.client.get_live_nodes(list(range(self.num_processes))))


def parse_address(text: str) -> tuple[str, int]:
    """``HOST:PORT`` (IPv6 as ``[ADDR]:PORT``) → ``(host, port)``; a wildcard host is refused."""
    host, sep, port = str(text).strip().rpartition(":")
    try:
        number = int(port)
    except ValueError:
        number = 0
    if not sep or not 1 <= number <= 65535:
        raise ValueError(f"--coordinator must be HOST:PORT with a port in [1, 65535], got {text!r}")
    if host in WILDCARDS:
        raise ValueError(
            f"--coordinator {text!r} names no host: the coordinator listens only on the address "
            "given, so give process 0's address on the cluster network (e.g. 10.0.0.1:1234)"
        )
    return host, number


def wait_reachable(host: str, port: int, timeout_s: float) -> None:
    """Retry a TCP connection to the coordinator until ``timeout_s``; ConnectionError after.

    JAX's own client aborts the process (a C++ fatal error, no Python exception) when the
    coordinator cannot be reached, so a process other than 0 checks first.
    """
    deadline = time.monotonic() + timeout_s
    last = "no answer"
    while True:
        try:
            with socket.create_connection((host.strip("[]"), port), timeout=2.0):
                return
        except OSError as err:
            last = err.strerror or type(err).__name__
        if time.monotonic() >= deadline:
            raise ConnectionError(
                f"cannot reach the sweep's coordinator at {host}:{port} within {timeout_s:g} s "
                f"({last}): start process 0 first, check the address and port, or raise --timeout"
            )
        time.sleep(0.25)


def _check_bindable(host: str, port: int) -> None:
    """Process 0: the coordinator's address must be this host's and its port free."""
    family = socket.AF_INET6 if ":" in host.strip("[]") else socket.AF_INET
    try:
        with socket.socket(family, socket.SOCK_STREAM) as sock:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.bind((host.strip("[]"), port))
    except OSError as err:
        raise ConnectionError(
            f"process 0 cannot listen on {host}:{port} ({err.strerror or err}): give an address "
            "of this host and a free port"
        ) from None


def _detected() -> tuple[str | None, int | None, int | None]:
    """The cluster's coordinator, size and rank as JAX detects them (Slurm, Open MPI, TPU)."""
    from jax._src import clusters  # JAX's detection, the same that initialize() runs

    found = clusters.ClusterEnv.auto_detect_unset_distributed_params(
        None, None, None, None, None, 60
    )
    return found[0], found[1], found[2]


def initialize(
    coordinator: str | None = None,
    num_processes: int | None = None,
    process_id: int | None = None,
    *,
    timeout_s: float = 60.0,
) -> Cluster:
    """Start ``jax.distributed`` for a sweep (before JAX's first computation).

    Args:
      coordinator: ``HOST:PORT`` of process 0 (``coordinator_address``); process 0 binds the
        coordinator service to exactly this address.
      num_processes: the number of processes N ≥ 1.
      process_id: this process's index in [0, N).
      timeout_s: how long to wait for the coordinator and the other processes, s.

      Without all three, JAX's cluster detection (Slurm, Open MPI) supplies them.

    Raises:
      ValueError: some but not all of the three, or values out of range (before any JAX call).
      ConnectionError: the coordinator cannot be reached (or bound) within ``timeout_s``.
    """
    given = {"--coordinator": coordinator, "--num-processes": num_processes}
    given["--process-id"] = process_id
    if all(v is None for v in given.values()):
        coordinator, num_processes, process_id = _detected()
        if None in (coordinator, num_processes, process_id):
            raise ValueError(
                "--distributed found no cluster (no Slurm or Open MPI job): pass --coordinator "
                "HOST:PORT --num-processes N --process-id I"
            )
    elif None in given.values():
        missing = ", ".join(k for k, v in given.items() if v is None)
        raise ValueError(
            "--distributed needs --coordinator, --num-processes and --process-id; "
            f"missing {missing}"
        )
    if not (isinstance(num_processes, int) and num_processes >= 1):
        raise ValueError(f"--num-processes must be an integer ≥ 1, got {num_processes!r}")
    if not (isinstance(process_id, int) and 0 <= process_id < num_processes):
        raise ValueError(
            f"--process-id must be an integer in [0, {num_processes}), got {process_id!r}"
        )
    if not timeout_s > 0:
        raise ValueError(f"--timeout must be a positive number of seconds, got {timeout_s!r}")
    host, port = parse_address(coordinator)
    if process_id == 0:
        _check_bindable(host, port)
    else:
        wait_reachable(host, port, timeout_s)
    import jax
    from jax._src import distributed

    # A process that dies must not take the others down: they finish their shares.
    jax.config.update("jax_enable_recoverability", True)
    jax.distributed.initialize(
        coordinator_address=f"{host}:{port}",
        num_processes=num_processes,
        process_id=process_id,
        cluster_detection_method="deactivate",
        coordinator_bind_address=f"{host}:{port}",
        initialization_timeout=max(1, int(timeout_s)),
        heartbeat_timeout_seconds=HEARTBEAT_S,
        shutdown_timeout_seconds=SHUTDOWN_S,
    )
    # Every process starts its backend now: the backends exchange their topologies once, all
    # together (a process that started it later would leave the others waiting).
    jax.devices()
    return Cluster(process_id, num_processes, f"{host}:{port}", distributed.global_state.client)


def share(pending: list, process_id: int, num_processes: int) -> list:
    """This process's members of ``pending``: every N-th from its index (balanced to one member,
    and members of every variant and C1 mixed, so no process gets only the slow ones)."""
    return pending[process_id::num_processes]


__all__ = ["HEARTBEAT_S", "Cluster", "initialize", "parse_address", "share", "wait_reachable"]
