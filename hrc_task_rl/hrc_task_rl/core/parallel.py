"""Parallel work on Ray: one engine for evaluation chunks (tasks) and training envs (actors).

:func:`ray_session` starts an embedded local Ray (this machine's CPUs, nothing to start by
hand) or connects to a running cluster (``address``, or the ``RAY_ADDRESS`` environment
variable); :func:`map_chunks` runs a function over chunks of work as Ray tasks and returns the
results in input order, so the output of a parallel run is the output of a serial one. A
chunk whose worker process (or node) dies is reported and run once more; a Python exception
raised by the chunk itself is not retried (the same input would raise again) and propagates.

``workers=1`` without an address and without a running Ray runs the chunks in this process,
one after the other: same function, same order, no Ray start-up cost.

Ray workers import the task's code from their own environment: the driver's for the
embedded Ray (it starts the workers), the environment ``ray start`` ran in for a cluster
node. A task function must therefore live in an installed package (or in the script run as
``__main__``, which Ray ships by value).
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from typing import Any

ADDRESS_ENV = "RAY_ADDRESS"
# The embedded Ray's shared-memory object store: task arguments and results here are small
# (seeds in, episode summaries out); Ray's default would reserve 30 % of RAM.
LOCAL_OBJECT_STORE_BYTES = 200 * 1024 * 1024
# Failures of the machinery, not of the chunk: the same chunk may succeed on another worker.
_RETRIED = ("WorkerCrashedError", "NodeDiedError", "ObjectLostError", "OwnerDiedError",
            "OutOfMemoryError", "LocalRayletDiedError", "ActorDiedError",
            "ActorUnavailableError")


def _ray():
    """The ``ray`` module, with token authentication said explicitly (``RAY_AUTH_MODE``,
    unless set): Ray then prints no notice about choosing it, and a driver connecting to a
    cluster by address presents the token the cluster's nodes share (~/.ray/auth_token or
    ``$RAY_AUTH_TOKEN``)."""
    if "RAY_AUTH_MODE" not in os.environ:
        os.environ["RAY_AUTH_MODE"] = "token"
        if "ray._raylet" in sys.modules:  # Ray read its configuration on import: again
            from ray._raylet import Config

            Config.initialize("")
    import ray

    return ray


def resolve_address(address: str | None) -> str | None:
    """``address``, else ``$RAY_ADDRESS``, else None (an embedded local Ray)."""
    return address or os.environ.get(ADDRESS_ENV) or None


def uses_ray(workers: int | None, address: str | None) -> bool:
    """Whether work with these options goes to Ray (True) or runs serially in-process."""
    return _ray().is_initialized() or resolve_address(address) is not None or workers != 1


def validate_workers(workers: int | None) -> None:
    if workers is not None and workers < 1:
        raise ValueError(f"workers must be >= 1 (or None: every CPU Ray has), got {workers}")


def init_ray(address: str | None = None, workers: int | None = None) -> bool:
    """Start an embedded Ray with ``workers`` CPUs (None: all of this machine's) or connect to
    the cluster at ``address`` / ``$RAY_ADDRESS``. Returns False when Ray was already running
    in this process (then it is left as it is, and not shut down by :func:`ray_session`)."""
    import logging

    ray = _ray()
    validate_workers(workers)
    if ray.is_initialized():
        return False
    # Worker logs stay in Ray's log folder (<temp dir>/session_latest/logs): the CLI
    # output stays the program's own. Errors are not lost: a failed task raises here with
    # its traceback, and a dead worker is reported by map_chunks.
    common = {"log_to_driver": False, "logging_level": logging.WARNING,
              "include_dashboard": False}
    address = resolve_address(address)
    if address is None:
        # "local": a new embedded Ray even when a `ray start` cluster runs on this machine
        # (ray.init() would attach to the newest one, where num_cpus is refused).
        ray.init(address="local", num_cpus=workers or os.cpu_count() or 1,
                 object_store_memory=LOCAL_OBJECT_STORE_BYTES, **common)
    else:
        ray.init(address=address, **common)
    return True


@contextlib.contextmanager
def ray_session(address: str | None = None, workers: int | None = None) -> Iterator[None]:
    """Ray for the block (when :func:`uses_ray`), shut down at its end if started here."""
    validate_workers(workers)
    started = uses_ray(workers, address) and init_ray(address, workers)
    try:
        yield
    finally:
        if started:
            _ray().shutdown()


def cluster_cpus() -> int:
    """CPUs of the running Ray cluster (every node)."""
    return max(1, int(_ray().cluster_resources().get("CPU", 1)))


def _run_chunk(fn: Callable, chunk: tuple) -> tuple[str, Any]:
    """The Ray task: the chunk's result and the id of the node that computed it."""
    import ray

    return ray.get_runtime_context().get_node_id(), fn(*chunk)


def map_chunks(fn: Callable, chunks: Sequence[tuple], *, workers: int | None = None,
               address: str | None = None, progress: bool = True, unit: str = "task",
               labels: Sequence[str] | None = None,
               on_result: Callable[[int, Any], None] | None = None) -> list:
    """``[fn(*chunk) for chunk in chunks]``, the chunks run as Ray tasks (one CPU each).

    At most ``workers`` chunks run at once (None: every CPU of the cluster). ``on_result(k,
    result)`` is called in input order as soon as chunks 0..k are done (for writing output
    as the run goes). A progress bar over finished chunks goes to stderr (``progress``).
    ``labels`` name the chunks in messages. A chunk whose worker or node died is reported on
    stderr and retried once; a second death raises RuntimeError. Runs in this process when
    :func:`uses_ray` says no; otherwise on the running Ray, or in a :func:`ray_session` of its
    own. The nodes that ran the chunks are named on stderr (first 12 hex digits of the id).
    """
    from tqdm import tqdm

    validate_workers(workers)
    chunks = [tuple(c) for c in chunks]
    labels = list(labels) if labels is not None else [f"chunk {k}" for k in range(len(chunks))]
    results: dict[int, Any] = {}
    emitted = 0
    bar = tqdm(total=len(chunks), unit=unit, disable=not progress, file=sys.stderr,
               dynamic_ncols=True)

    def finished(k: int, result: Any) -> None:
        nonlocal emitted
        results[k] = result
        bar.update(1)
        while emitted in results:
            if on_result is not None:
                on_result(emitted, results[emitted])
            emitted += 1

    nodes = None
    try:
        if not uses_ray(workers, address):
            for k, chunk in enumerate(chunks):
                finished(k, fn(*chunk))
        else:
            with ray_session(address, workers):
                nodes = list(_map_on_ray(fn, chunks, workers, labels, finished, bar).values())
    finally:
        bar.close()
    if nodes is not None:
        print(f"[ray] {len(chunks)} {unit}(s) ran on {len(set(nodes))} node(s): "
              + ", ".join(f"{node[:12]} {nodes.count(node)}" for node in sorted(set(nodes))),
              file=sys.stderr)
    return [results[k] for k in range(len(chunks))]


def _map_on_ray(fn: Callable, chunks: list[tuple], workers: int | None, labels: list[str],
                finished: Callable[[int, Any], None], bar) -> dict[int, str]:
    """Submit with at most ``workers`` in flight; returns the node id of every chunk."""
    ray = _ray()
    retried = tuple(getattr(ray.exceptions, name) for name in _RETRIED)
    task = ray.remote(num_cpus=1, max_retries=0)(_run_chunk)
    fn_ref = ray.put(fn)
    limit = workers or cluster_cpus()
    pending: dict[Any, int] = {}
    attempts = [0] * len(chunks)
    nodes: dict[int, str] = {}
    queue = list(range(len(chunks)))
    try:
        while queue or pending:
            while queue and len(pending) < limit:
                k = queue.pop(0)
                attempts[k] += 1
                pending[task.remote(fn_ref, chunks[k])] = k
            (ref,), _ = ray.wait(list(pending), num_returns=1)
            k = pending.pop(ref)
            try:
                node, result = ray.get(ref)
            except retried as error:
                summary = str(error).strip().splitlines()[0] if str(error).strip() else ""
                if attempts[k] > 1:
                    raise RuntimeError(f"{labels[k]}: its worker died twice "
                                       f"({type(error).__name__}: {summary})") from error
                bar.write(f"[ray] {labels[k]}: worker died ({type(error).__name__}: "
                          f"{summary}); retrying it once", file=sys.stderr)
                queue.insert(0, k)
                continue
            nodes[k] = node
            finished(k, result)
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
    return nodes
