"""Start ROS 2 node executables the way `ros2 run` does, as supervised process groups.

`ros2 run PKG EXE ARGS` is a lookup: ament index -> <prefix of PKG>/lib/PKG/EXE, then exec.
This module does the same lookup (so the install tree works unchanged with the real ros2cli)
and adds what tests and bring-up need: each node in its own process group with a log file,
graceful SIGINT -> SIGTERM -> SIGKILL shutdown, removal of FastDDS shared-memory segments
that a killed process of ours left behind, and nodes that end with their supervisor (a
supervisor killed with SIGKILL, which runs no cleanup, leaves no orphan graph behind).

For tests and benches (one module both import): ``claimed_domain()`` holds an exclusive claim
on a free ROS_DOMAIN_ID, and ``RosPeer`` is an rclpy node in the calling process on that
domain with waiting helpers.
"""

from __future__ import annotations

import contextlib
import ctypes
import fcntl
import os
import signal
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

SHM_DIR = Path("/dev/shm")
_PR_SET_PDEATHSIG = 1
# Resolved before any fork: the child only calls it (no imports or allocation after fork).
_prctl = ctypes.CDLL(None, use_errno=True).prctl
PROFILES_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"
# Announce participants every 0.5 s (see the file for why): the default FastDDS profile of every
# graph process and of every process hosting a SpinningNode, unless one is set already.
DISCOVERY_PROFILE = Path(__file__).resolve().parent / "fastdds_discovery.xml"


def default_fastdds_profile(env, profile: Path = DISCOVERY_PROFILE) -> None:
    """Make ``profile`` the FastDDS profile of ``env`` (a mapping) unless one is set.

    FastDDS reads its profiles once per process, at the first participant: for os.environ
    this only takes effect before the process's first rclpy context.
    """
    env.setdefault(PROFILES_VARIABLE, str(profile))


def _end_with_parent(parent_pid: int):
    """preexec_fn: the kernel sends SIGTERM to the child when the supervising thread ends.

    Linux ties PR_SET_PDEATHSIG to the thread that forked, so nodes must be started from a
    thread that lives as long as the graph (the main thread, as everywhere here).
    """
    def preexec() -> None:
        _prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        if os.getppid() != parent_pid:  # the parent died before prctl took effect
            os._exit(1)
    return preexec


def find_executable(package: str, executable: str) -> Path:
    """Resolve PKG/EXE exactly like `ros2 run`: <package prefix>/lib/<package>/<executable>."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError as exc:
        raise LookupError(f"package '{package}' not found in AMENT_PREFIX_PATH") from exc
    path = Path(prefix) / "lib" / package / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        available = sorted(p.name for p in (Path(prefix) / "lib" / package).glob("*"))
        raise LookupError(f"no executable '{executable}' in package '{package}' "
                          f"(available: {', '.join(available) or 'none'})")
    return path


def ros_args(
    name: str | None = None,
    namespace: str | None = None,
    params: dict | None = None,
    param_files: list[str] | tuple[str, ...] = (),
    remaps: dict[str, str] | None = None,
) -> list[str]:
    """Build the `--ros-args ...` tail of a node command line."""
    args: list[str] = []
    if name:
        args += ["-r", f"__node:={name}"]
    if namespace:
        args += ["-r", f"__ns:={namespace}"]
    for path in param_files:
        args += ["--params-file", str(path)]
    for key, value in (params or {}).items():
        args += ["-p", f"{key}:={_param_literal(value)}"]
    for src, dst in (remaps or {}).items():
        args += ["-r", f"{src}:={dst}"]
    return ["--ros-args", *args] if args else []


def _param_literal(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_param_literal(v) for v in value) + "]"
    return str(value)


def fastdds_segments() -> set[str]:
    """Names of the FastDDS shared-memory files currently in /dev/shm."""
    if not SHM_DIR.is_dir():
        return set()
    prefixes = ("fastrtps_", "fastdds_", "sem.fastrtps_", "sem.fastdds_")
    return {p.name for p in SHM_DIR.iterdir() if p.name.startswith(prefixes)}


def _lock_is_free(path: Path) -> bool:
    """True when nobody holds a flock on `path` (FastDDS owners hold their segment's _el)."""
    try:
        with open(path, "rb") as handle:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                return False
            fcntl.flock(handle, fcntl.LOCK_UN)
            return True
    except FileNotFoundError:
        return False


def dead_fastdds_segments(candidates: set[str]) -> set[str]:
    """The files among `candidates` that belong to a segment no live process holds.

    FastDDS names a segment ``fastrtps_<guid>`` or ``fastrtps_port<N>`` and keeps a flock on
    ``<segment>_el`` while a participant uses it (a ``sem.<segment>_mutex`` may go with it); a
    process killed with SIGKILL cannot remove them. This is what `fastdds shm clean` checks.
    """
    dead = set()
    for name in candidates:
        if name.startswith("sem.") or name.endswith(("_el", "_sl")):
            continue
        if _lock_is_free(SHM_DIR / (name + "_el")):
            dead |= {name, name + "_el", name + "_sl", f"sem.{name}_mutex"} & candidates
    return dead


def clean_dead_fastdds_segments(before: set[str]) -> list[str]:
    """Remove dead FastDDS segments that appeared since `before` (never anybody else's)."""
    removed = sorted(dead_fastdds_segments(fastdds_segments() - before))
    for name in removed:
        (SHM_DIR / name).unlink(missing_ok=True)
    return removed


@dataclass
class NodeProcess:
    """One node executable running in its own process group."""

    label: str
    argv: list[str]
    log_path: Path
    env: dict[str, str]
    popen: subprocess.Popen | None = field(default=None, repr=False)

    def start(self) -> NodeProcess:
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        log = open(self.log_path, "wb")  # noqa: SIM115 - owned by the child for its lifetime
        try:
            self.popen = subprocess.Popen(
                self.argv, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                env=self.env, start_new_session=True,
                preexec_fn=_end_with_parent(os.getpid()),
            )
        finally:
            log.close()
        return self

    @property
    def pid(self) -> int:
        assert self.popen is not None, "not started"
        return self.popen.pid

    def poll(self) -> int | None:
        return None if self.popen is None else self.popen.poll()

    def is_running(self) -> bool:
        return self.popen is not None and self.popen.poll() is None

    def log_text(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except FileNotFoundError:
            return ""

    def signal_group(self, sig: int) -> None:
        if self.popen is None:
            return
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.popen.pid, sig)

    def stop(self, timeout: float = 10.0) -> int | None:
        """SIGINT the group (what Ctrl-C does), escalate to SIGTERM then SIGKILL; reap it."""
        if self.popen is None:
            return None
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            if self.popen.poll() is not None:
                break
            self.signal_group(sig)
            try:
                self.popen.wait(timeout=wait)
            except subprocess.TimeoutExpired:
                continue
        # Children that outlived the leader still belong to the group.
        self.signal_group(signal.SIGKILL)
        return self.popen.wait()

    def kill(self) -> int | None:
        """SIGKILL the whole group at once (fault injection)."""
        self.signal_group(signal.SIGKILL)
        return None if self.popen is None else self.popen.wait()


class Graph:
    """A set of node processes sharing one ROS environment; a context manager.

    Args:
        log_dir: where each node's stdout/stderr goes (``<label>.log``).
        domain_id: ROS_DOMAIN_ID for every process of this graph (None keeps the environment's).
        extra_env: further environment variables for the processes.
        fastdds_profile: the processes' FastDDS XML profile unless the environment names one
            (default DISCOVERY_PROFILE; the bring-up passes its lease profile).
    """

    def __init__(self, log_dir: str | Path, domain_id: int | None = None,
                 extra_env: dict[str, str] | None = None,
                 fastdds_profile: Path = DISCOVERY_PROFILE) -> None:
        self.log_dir = Path(log_dir)
        self.env = dict(os.environ)
        if domain_id is not None:
            self.env["ROS_DOMAIN_ID"] = str(domain_id)
        self.env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        default_fastdds_profile(self.env, fastdds_profile)
        self.env["PYTHONUNBUFFERED"] = "1"
        self.env.update(extra_env or {})
        self.processes: list[NodeProcess] = []
        self._shm_before = fastdds_segments()

    def start(self, package: str, executable: str, *, label: str | None = None,
              name: str | None = None, namespace: str | None = None,
              params: dict | None = None, param_files: list[str] | tuple[str, ...] = (),
              remaps: dict[str, str] | None = None, args: list[str] | None = None) -> NodeProcess:
        """Start PKG/EXE like `ros2 run PKG EXE [args] --ros-args ...`."""
        path = find_executable(package, executable)
        argv = [str(path), *(args or []),
                *ros_args(name, namespace, params, param_files, remaps)]
        label = label or name or executable
        proc = NodeProcess(label, argv, self.log_dir / f"{label}.log", dict(self.env))
        self.processes.append(proc.start())
        return proc

    def start_command(self, label: str, argv: list[str]) -> NodeProcess:
        """Start an arbitrary command (e.g. a python test peer) under the same supervision."""
        proc = NodeProcess(label, list(argv), self.log_dir / f"{label}.log", dict(self.env))
        self.processes.append(proc.start())
        return proc

    def stop_all(self, timeout: float = 10.0) -> dict[str, int | None]:
        """Stop every process (newest first) and clean segments our dead processes left."""
        codes = {}
        for proc in reversed(self.processes):
            codes[proc.label] = proc.stop(timeout)
        clean_dead_fastdds_segments(self._shm_before)
        return codes

    def wait_any_exit(self, timeout: float) -> NodeProcess | None:
        """Return the first process that has exited within `timeout` seconds, else None."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for proc in self.processes:
                if proc.poll() is not None:
                    return proc
            time.sleep(0.05)
        return None

    def __enter__(self) -> Graph:
        return self

    def __exit__(self, *exc) -> None:
        self.stop_all()


class SpinningNode:
    """An rclpy node on its own Context (and domain), spun by a background thread.

    For processes that take part in a graph without owning the global rclpy context (tests, the
    evaluation recorder). `close()` stops and joins the thread before shutting the context down:
    a spin thread still running at interpreter exit aborts the process.
    """

    def __init__(self, name: str, domain_id: int | None = None) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.domain_id = domain_id
        default_fastdds_profile(os.environ)  # a test process, the evaluation recorder
        self.context = rclpy.Context()
        kwargs = {} if domain_id is None else {"domain_id": int(domain_id)}
        rclpy.init(context=self.context, **kwargs)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


# Each test graph gets a ROS_DOMAIN_ID of its own, claimed with an exclusive lock file so that
# concurrently running pytest sessions never share one (two graphs on one domain exchange
# messages). FastDDS uses UDP ports 7400 + 250 * domain and up; domains above 101 reach into
# Linux's ephemeral port range (32768+), where other sockets can take those ports and break
# discovery, so tests use 50..101 (not 42, the workspace default, nor 77, the benches').
TEST_DOMAINS = tuple(d for d in range(50, 102) if d not in (42, 77))
_LOCK_DIR = Path(tempfile.gettempdir()) / "hrc_ros_domains"
_UDP_TABLES = (Path("/proc/net/udp"), Path("/proc/net/udp6"))


def domain_in_use(domain: int) -> bool:
    """True while a UDP port of the domain's FastDDS range (7400 + 250 * domain, + 250) is bound:
    a graph no lock file knows of (another tool, an orphan) is running there."""
    base = 7400 + 250 * domain
    for table in _UDP_TABLES:
        if table.exists():
            for line in table.read_text().splitlines()[1:]:
                if base <= int(line.split()[1].rsplit(":", 1)[1], 16) < base + 250:
                    return True
    return False


@contextlib.contextmanager
def claimed_domain(timeout: float = 120.0):
    """Hold an exclusive claim on a free test domain for the duration of the block."""
    _LOCK_DIR.mkdir(exist_ok=True)
    start = os.getpid() % len(TEST_DOMAINS)
    deadline = time.monotonic() + timeout
    while True:
        for k in range(len(TEST_DOMAINS)):
            domain = TEST_DOMAINS[(start + k) % len(TEST_DOMAINS)]
            handle = open(_LOCK_DIR / f"{domain}.lock", "w")  # noqa: SIM115 - held below
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                handle.close()
                continue
            if domain_in_use(domain):
                fcntl.flock(handle, fcntl.LOCK_UN)
                handle.close()
                continue
            try:
                yield domain
            finally:
                fcntl.flock(handle, fcntl.LOCK_UN)
                handle.close()
            return
        if time.monotonic() > deadline:
            raise RuntimeError(f"no free ROS test domain among {TEST_DOMAINS} for {timeout} s")
        time.sleep(0.5)


class RosPeer(SpinningNode):
    """An rclpy node in the test process on the test's domain, spun in a background thread."""

    def __init__(self, domain_id: int, name: str = "test_peer") -> None:
        super().__init__(name, domain_id)

    def wait_for(self, predicate: Callable[[], bool], timeout: float, what: str = "") -> None:
        """Block until predicate() is true; fail the test with `what` after timeout seconds.

        `what` is formatted after the timeout, so an f-string there shows the state at failure
        only if it is passed as a callable returning the text.
        """
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            time.sleep(0.01)
        text = what() if callable(what) else what
        raise AssertionError(f"timed out after {timeout:.0f} s waiting for {text or predicate}")

    def collect(self, msg_type, topic: str, qos=10) -> list:
        """Subscribe and return the (growing) list of received messages."""
        received: list = []
        self.node.create_subscription(msg_type, topic, received.append, qos)
        return received

    def call(self, client, request, timeout: float = 15.0):
        """Call a service (waiting for it first) and return the response."""
        if not client.wait_for_service(timeout_sec=timeout):
            raise AssertionError(f"service {client.srv_name} not available after {timeout} s")
        future = client.call_async(request)
        self.wait_for(future.done, timeout, f"response of {client.srv_name}")
        return future.result()
