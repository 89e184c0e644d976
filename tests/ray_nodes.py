"""A Ray cluster of two nodes on this machine, started with `ray start` as a user would.

The head and a second node run as separate process groups (``ray start --block``) in a
private temp folder, from this process's environment (so their workers import the same
workspace); stopping kills exactly those process groups and any process still running from
that folder — never `ray stop`, which would stop every Ray of the machine.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

RAY = str(Path(sys.executable).with_name("ray"))
NODE_OPTIONS = ["--num-cpus", "1", "--object-store-memory", str(100 * 1024 * 1024),
                "--disable-usage-stats", "--block"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("", 0))
        return s.getsockname()[1]


def node_ip() -> str:
    from ray.util import get_node_ip_address

    return get_node_ip_address()


def _processes_in(folder: str) -> list[int]:
    import psutil

    pids = []
    for process in psutil.process_iter(["pid", "cmdline"]):
        with contextlib.suppress(psutil.Error):
            if any(folder in arg for arg in process.info["cmdline"] or ()):
                pids.append(process.info["pid"])
    return pids


def wait_for_nodes(address: str, count: int, timeout: float, env: dict) -> None:
    """Until the cluster at ``address`` has ``count`` live nodes (`ray status` as probe)."""
    deadline = time.monotonic() + timeout
    while True:
        status = subprocess.run([RAY, "status", "--address", address], capture_output=True,
                                text=True, check=False, env=env)
        if status.returncode == 0 and status.stdout.count("node_") >= count:
            return
        if time.monotonic() > deadline:
            raise RuntimeError(f"the Ray cluster at {address} did not reach {count} nodes in "
                               f"{timeout} s:\n{status.stdout}\n{status.stderr}")
        time.sleep(0.5)


def task_processes(title: str, roots) -> list:
    """Ray worker processes (psutil) below the ``roots`` processes (the `ray start` ones) now
    running a task named ``title`` (Ray sets a busy worker's title to ``ray::<task>``)."""
    import psutil

    found = []
    for root in roots:
        with contextlib.suppress(psutil.Error):
            for process in psutil.Process(root.pid).children(recursive=True):
                with contextlib.suppress(psutil.Error):
                    if (process.cmdline() or [""])[0].startswith(f"ray::{title}"):
                        found.append(process)
    return found


@contextlib.contextmanager
def two_node_cluster(timeout: float = 300.0):
    """Yield (the head's address ``ip:port``, the `ray start` processes) of a running head
    and second node, one CPU each."""
    # Short: Ray's Unix socket paths below it must stay under 108 characters.
    folder = tempfile.mkdtemp(prefix="hrc_ray_", dir="/tmp")
    env = {**os.environ, "RAY_AUTH_MODE": os.environ.get("RAY_AUTH_MODE", "token")}
    address = f"{node_ip()}:{free_port()}"
    logs = Path(folder) / "start"
    logs.mkdir()
    groups = []

    def start(name: str, *args: str) -> None:
        with (logs / f"{name}.log").open("w") as log:
            groups.append(subprocess.Popen([RAY, "start", *args, *NODE_OPTIONS], env=env,
                                           stdout=log, stderr=subprocess.STDOUT,
                                           start_new_session=True))

    try:
        start("head", "--head", "--port", address.rsplit(":", 1)[1], "--temp-dir", folder,
              "--include-dashboard", "false")
        wait_for_nodes(address, 1, timeout, env)
        start("node", "--address", address)
        wait_for_nodes(address, 2, timeout, env)
        yield address, groups
    finally:
        for process in groups:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(process.pid, signal.SIGTERM)
        for process in groups:
            try:
                process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()
        for pid in _processes_in(folder):  # anything that left the groups
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        shutil.rmtree(folder, ignore_errors=True)
