"""Where a sweep's tasks run: a local process pool (the default) or Ray tasks.

An experiment is a list of independent tasks (one per seed x learner x budget;
each trains, evaluates and returns a JSON-ready dict). An executor maps one
module-level function over them and returns the results **in task order**,
whatever order they finish in, so the aggregate of a sweep does not depend on
where it ran:

- :class:`LocalExecutor`: ``jobs`` worker processes (``ProcessPoolExecutor``),
  or the calling process alone when ``jobs`` is 1.
- :class:`RayExecutor`: one Ray task of one CPU per item, on the cluster at
  ``address`` (``HOST:PORT`` of a head started with ``ray start --head``,
  or ``auto`` for the cluster this machine has joined), or on a single-node
  Ray that it starts on this machine with ``num_cpus`` CPUs, bound to the
  loopback interface.

Ray is the optional extra ``[cluster]``; :func:`make_executor` refuses
``ray`` without it, and a malformed or unreachable address, with one error
naming the flag before any task starts.
"""

from __future__ import annotations

import ipaddress
import logging
import os
import re
import socket
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar

from bagbot.interrupts import worker_signals
from plugins.errors import BagbotError, InvalidValueError

log = logging.getLogger(__name__)

T = TypeVar("T")
R = TypeVar("R")

#: Executor names, as ``--executor`` takes them; the first is the default.
EXECUTORS = ("local", "ray")
#: How long to wait for a Ray head's port to answer before refusing the address.
CONNECT_TIMEOUT_S = 5.0
INSTALL_HINT = "pip install 'bagbot[cluster]'"

_HOST_PORT = re.compile(r"^(?P<host>\[[0-9a-fA-F:.]+\]|[A-Za-z0-9.-]+):(?P<port>\d+)$")
_LABEL = r"[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?"
_HOST_NAME = re.compile(rf"^{_LABEL}(\.{_LABEL})*$")


class ClusterError(BagbotError):
    """The Ray cluster cannot be used (not installed, not reachable, refused us).

    Attributes:
        address: The address asked for (None: a local single-node Ray).
        reason: What is wrong.
    """

    def __init__(self, address: str | None, reason: str) -> None:
        self.address = address
        self.reason = reason
        where = f"--address={address!r}" if address else "--executor ray (local)"
        super().__init__(f"{where}: {reason}")


class Executor(Protocol):
    """Maps a function over tasks; results come back in task order."""

    name: str

    def map(
        self,
        fn: Callable[[T], R],
        tasks: Sequence[T],
        on_done: Callable[[R, int, int], None] | None = None,
    ) -> list[R]:
        """``[fn(t) for t in tasks]``; ``on_done(result, done, total)`` as each finishes."""
        ...


@dataclass(frozen=True)
class LocalExecutor:
    """``jobs`` worker processes on this machine (1: in the calling process)."""

    jobs: int = 1
    name: str = "local"

    def __post_init__(self) -> None:
        """Refuse a worker count below one."""
        if (
            isinstance(self.jobs, bool)
            or not isinstance(self.jobs, int)
            or self.jobs < 1
        ):
            raise InvalidValueError("--jobs", self.jobs, "an integer >= 1")

    def map(
        self,
        fn: Callable[[T], R],
        tasks: Sequence[T],
        on_done: Callable[[R, int, int], None] | None = None,
    ) -> list[R]:
        """Run the tasks in order (``pool.map`` keeps it); report each as it is collected."""
        results: list[R] = []
        if self.jobs > 1:
            with ProcessPoolExecutor(
                max_workers=self.jobs, initializer=worker_signals
            ) as pool:
                for result in pool.map(fn, tasks):
                    results.append(result)
                    if on_done:
                        on_done(result, len(results), len(tasks))
            return results
        for task in tasks:
            results.append(fn(task))
            if on_done:
                on_done(results[-1], len(results), len(tasks))
        return results


def check_ray_address(address: str) -> str:
    """The address, stripped, if it has a form Ray accepts; else InvalidValueError.

    Accepted: ``auto`` and ``HOST:PORT`` with a host name or an IP address
    (IPv6 in brackets) and a port in 1..65535. (The Ray Client's
    ``ray://`` is not offered: run the sweep on a node of the cluster.)
    """
    expected = "HOST:PORT of a Ray head (ray start --head prints it) or auto"
    text = address.strip() if isinstance(address, str) else address
    if not isinstance(text, str) or not text:
        raise InvalidValueError("--address", address, expected)
    if text == "auto":
        return text
    match = _HOST_PORT.match(text)
    if match is None:
        raise InvalidValueError("--address", address, expected)
    host, port = match["host"], int(match["port"])
    if not 1 <= port <= 65535:
        raise InvalidValueError("--address", address, f"{expected}; port in 1..65535")
    if host.startswith("["):
        try:
            ipaddress.IPv6Address(host[1:-1])
        except ValueError:
            raise InvalidValueError("--address", address, expected) from None
    elif host.replace(".", "").isdigit():  # dotted numbers: an IPv4 address
        try:
            ipaddress.IPv4Address(host)
        except ValueError:
            raise InvalidValueError("--address", address, expected) from None
    elif len(host) > 253 or not _HOST_NAME.match(host):
        raise InvalidValueError("--address", address, expected)
    return text


def _probe(address: str) -> None:
    """Refuse an address where nothing listens, before Ray's long reconnect loop."""
    if address == "auto":
        return
    host, _, port = address.rpartition(":")
    host = host.strip("[]")
    try:
        with socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT_S):
            pass
    except OSError as exc:
        raise ClusterError(
            address,
            f"no Ray head answers there ({exc.strerror or exc}); start one with "
            "'ray start --head' and pass the address it prints",
        ) from None


def _import_ray(address: str | None) -> Any:
    """Import Ray, or refuse with the install command."""
    if "ray" not in sys.modules:
        # Nothing of a sweep is for Ray's usage statistics service.
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
        if address is None:
            # A single-node Ray needs no other interface: keep it on loopback.
            os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    try:
        import ray
    except ImportError:
        raise ClusterError(
            address, f"Ray is not installed; install the extra: {INSTALL_HINT}"
        ) from None
    return ray


@dataclass(frozen=True)
class RayExecutor:
    """One Ray task of one CPU per item, on a cluster or a local single-node Ray.

    Attributes:
        address: ``HOST:PORT`` or ``auto``; None starts a
            single-node Ray on this machine (and stops it after the sweep).
        num_cpus: CPUs of that single-node Ray (None: Ray counts them); only
            without an address.
    """

    address: str | None = None
    num_cpus: int | None = None
    name: str = "ray"

    def __post_init__(self) -> None:
        """Check the address's form and the CPU count (no connection yet)."""
        if self.address is not None:
            object.__setattr__(self, "address", check_ray_address(self.address))
            if self.num_cpus is not None:
                raise InvalidValueError(
                    "--jobs",
                    self.num_cpus,
                    "no value with --address (the cluster's nodes set their CPUs)",
                )
        elif self.num_cpus is not None and (
            isinstance(self.num_cpus, bool)
            or not isinstance(self.num_cpus, int)
            or self.num_cpus < 1
        ):
            raise InvalidValueError("--jobs", self.num_cpus, "an integer >= 1")

    def _connect(self) -> tuple[Any, bool]:
        """Ray, connected; True when this call started it (and must stop it)."""
        if self.address is not None:
            _probe(self.address)  # a dead address is refused before Ray loads
        ray = _import_ray(self.address)
        if ray.is_initialized():  # an embedding program's (or a test's) Ray
            return ray, False
        # Workers' logs stay in Ray's session folder: the terminal keeps its one bar.
        kwargs: dict[str, Any] = {
            "log_to_driver": False,
            "logging_level": logging.WARNING,
        }
        if self.address is None:
            # "local" starts a new node even when RAY_ADDRESS names a cluster.
            kwargs.update(address="local", num_cpus=self.num_cpus)
            kwargs["include_dashboard"] = False
        else:
            kwargs["address"] = self.address
        try:
            ray.init(**kwargs)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            first = (
                str(exc).strip().splitlines()[0]
                if str(exc).strip()
                else type(exc).__name__
            )
            raise ClusterError(
                self.address, f"Ray could not connect: {first}"
            ) from None
        return ray, True

    def map(
        self,
        fn: Callable[[T], R],
        tasks: Sequence[T],
        on_done: Callable[[R, int, int], None] | None = None,
    ) -> list[R]:
        """Submit every task, collect them as they finish, return them in task order."""
        ray, started = self._connect()
        try:
            remote = ray.remote(num_cpus=1, max_retries=0)(fn)
            refs = [remote.remote(task) for task in tasks]
            index = {ref: k for k, ref in enumerate(refs)}
            results: dict[int, R] = {}
            pending = list(refs)
            log.info("ray: %d tasks on %s", len(refs), ray.cluster_resources())
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                for ref in ready:
                    results[index[ref]] = _get(ray, ref)
                    if on_done:
                        on_done(results[index[ref]], len(results), len(refs))
            return [results[k] for k in range(len(refs))]
        finally:
            if started:
                ray.shutdown()


def _get(ray: Any, ref: Any) -> Any:
    """``ray.get``, re-raising a task's own BagbotError as the local pool would."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as exc:
        if isinstance(exc.cause, BagbotError):
            raise exc.cause from None
        raise


def make_executor(
    name: str, jobs: int | None = None, address: str | None = None
) -> Executor:
    """The executor ``--executor name`` asks for, its flags checked.

    ``jobs``: worker processes of the local pool (default 1), or the CPUs of
    a single-node Ray (default: all). ``address``: only with ``ray``.
    """
    if name not in EXECUTORS:
        raise InvalidValueError("--executor", name, "one of " + ", ".join(EXECUTORS))
    if name == "local":
        if address is not None:
            raise InvalidValueError(
                "--address",
                address,
                "no value with --executor local (give --executor ray)",
            )
        return LocalExecutor(1 if jobs is None else jobs)
    if address is not None:
        # Check the form first: a bad address is refused even without Ray installed.
        check_ray_address(address)
    return RayExecutor(address=address, num_cpus=jobs)
