"""Bring up the hrc node graph from launch_scripts/graph.yaml, each node a separate process.

Usage:
  python launch_scripts/hrc_bringup.py [--profile sim|real | --real] [--duration S]
      [--param NODE:KEY=VALUE ...] [--remap NODE:FROM=TO ...] [--domain ID] [--demo]

Every node is started the way `ros2 run` starts it (ament index -> lib/<pkg>/<exe>) with its
package's installed config YAML, then the entry's `params`, `remaps` and `namespace` from the
graph file, then the command line's --param/--remap. Nodes whose executable is not installed
are reported and skipped, never faked. Ctrl-C / SIGTERM stops the whole graph (SIGINT to each
process group, then SIGTERM, then SIGKILL) and removes the FastDDS shared memory our processes
left. A node that exits is reported with its exit code; if its entry says `restart: true` it is
started again (at most `max_restarts` times), otherwise the rest of the graph is stopped (exit
status 0 when that node ended with 0 — e.g. a task_planner with episodes:=N — else 1).

Nodes get a 4 s DDS participant lease (fastdds_lease.xml; FastDDS's default is 20 s) so a
crashed node leaves the others' ROS graph within seconds; set FASTRTPS_DEFAULT_PROFILES_FILE to
use a profile of your own.

--real starts everything but sim_node (graph.yaml lists what the robot driver, the camera and
the skeleton source must provide). --demo is the `make run` job (launch_scripts/hrc_demo.py).
"""

from __future__ import annotations

import argparse
import signal
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from hrc_graph import Graph, NodeProcess, find_executable

HERE = Path(__file__).resolve().parent
LEASE_PROFILE = HERE / "fastdds_lease.xml"
ENTRY_KEYS = {"name", "package", "executable", "config", "params", "remaps", "namespace",
              "profiles", "restart", "max_restarts"}
DEFAULT_MAX_RESTARTS = 3


def load_graph(path: Path, profile: str) -> list[dict]:
    """The node entries of `path` that run in `profile` (validated)."""
    spec = yaml.safe_load(Path(path).read_text())
    nodes = spec.get("nodes") if isinstance(spec, dict) else None
    if not isinstance(nodes, list):
        raise ValueError(f"{path}: expected a top-level 'nodes' list")
    selected = []
    for entry in nodes:
        if not isinstance(entry, dict):
            raise ValueError(f"{path}: node entry {entry!r} is not a mapping")
        missing = {"name", "package", "executable"} - set(entry)
        if missing:
            raise ValueError(f"{path}: node entry {entry} lacks {sorted(missing)}")
        unknown = set(entry) - ENTRY_KEYS
        if unknown:
            raise ValueError(f"{path}: node {entry['name']}: unknown keys {sorted(unknown)} "
                             f"(known: {sorted(ENTRY_KEYS)})")
        for key in ("params", "remaps"):
            if not isinstance(entry.get(key, {}), dict):
                raise ValueError(f"{path}: node {entry['name']}: '{key}' must be a mapping")
        if profile in entry.get("profiles", ["sim", "real"]):
            selected.append(entry)
    return selected


def config_files(entry: dict) -> list[str]:
    """Installed config files of a node entry (share/<pkg>/config/<file>)."""
    from ament_index_python.packages import get_package_share_directory

    share = Path(get_package_share_directory(entry["package"])) / "config"
    return [str(share / name) for name in entry.get("config", []) if (share / name).exists()]


def parse_overrides(items: list[str], what: str) -> dict[str, dict]:
    """["task_planner:strategy=random"] -> {"task_planner": {"strategy": "random"}} (typed)."""
    out: dict[str, dict] = {}
    for item in items:
        node, colon, rest = item.partition(":")
        key, equals, value = rest.partition("=")
        if not (colon and equals and node and key):
            raise ValueError(f"--{what} expects NODE:KEY=VALUE, got {item!r}")
        out.setdefault(node, {})[key] = yaml.safe_load(value) if what == "param" else value
    return out


@dataclass
class Supervised:
    """One graph entry, its current process and how often it was restarted."""

    entry: dict
    params: dict
    remaps: dict
    process: NodeProcess | None = None
    restarts: int = 0
    max_restarts: int = field(default=DEFAULT_MAX_RESTARTS)

    def start(self, graph: Graph) -> NodeProcess:
        entry = self.entry
        self.process = graph.start(
            entry["package"], entry["executable"], name=entry["name"],
            namespace=entry.get("namespace"), param_files=config_files(entry),
            params=self.params or None, remaps=self.remaps or None,
            label=entry["name"] if not self.restarts else f"{entry['name']}.{self.restarts}")
        return self.process


def supervise(graph: Graph, nodes: list[Supervised], stop: dict, duration: float) -> int:
    """Watch the graph until a signal, the duration, or a node exit that is not restarted."""
    deadline = time.monotonic() + duration if duration else None
    while stop["signal"] is None and (deadline is None or time.monotonic() < deadline):
        dead = graph.wait_any_exit(0.2)
        if dead is None:
            continue
        node = next(n for n in nodes if n.process is dead)
        code = dead.poll()
        name = node.entry["name"]
        if node.entry.get("restart") and node.restarts < node.max_restarts:
            node.restarts += 1
            graph.processes.remove(dead)
            print(f"[bringup] {name} exited with code {code}; restarting "
                  f"({node.restarts}/{node.max_restarts}). Last log lines:\n"
                  f"{dead.log_text()[-1000:]}", flush=True)
            proc = node.start(graph)
            print(f"[bringup] restarted {name} (pid {proc.pid}), log {proc.log_path}", flush=True)
            continue
        why = ("restart limit reached" if node.entry.get("restart") else "no restart")
        print(f"[bringup] {name} exited with code {code} ({why}); stopping the graph. "
              f"Last log lines:\n{dead.log_text()[-2000:]}", flush=True)
        return 0 if code == 0 else 1
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--demo" in argv:  # everything else on the line is the demo's (see hrc_demo --help)
        import hrc_demo

        return hrc_demo.main([a for a in argv if a != "--demo"])
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--graph", type=Path, default=HERE / "graph.yaml")
    parser.add_argument("--profile", choices=("sim", "real"), default="sim")
    parser.add_argument("--real", action="store_true", help="same as --profile real")
    parser.add_argument("--duration", type=float, default=0.0,
                        help="stop after this many seconds (0 = run until Ctrl-C)")
    parser.add_argument("--param", action="append", default=[], metavar="NODE:KEY=VALUE")
    parser.add_argument("--remap", action="append", default=[], metavar="NODE:FROM=TO")
    parser.add_argument("--domain", type=int, default=None, help="ROS_DOMAIN_ID of the graph")
    parser.add_argument("--demo", action="store_true",
                        help="the `make run` job: see launch_scripts/hrc_demo.py")
    parser.add_argument("--log-dir", type=Path, default=None)
    options = parser.parse_args(argv)
    profile = "real" if options.real else options.profile
    try:
        entries = load_graph(options.graph, profile)
        params = parse_overrides(options.param, "param")
        remaps = parse_overrides(options.remap, "remap")
    except ValueError as exc:
        print(f"[bringup] {exc}", file=sys.stderr)
        return 2
    unknown = (set(params) | set(remaps)) - {e["name"] for e in entries}
    if unknown:
        print(f"[bringup] --param/--remap name nodes not in profile {profile}: "
              f"{sorted(unknown)}", file=sys.stderr)
        return 2

    nodes, missing = [], []
    for entry in entries:
        try:
            find_executable(entry["package"], entry["executable"])
        except LookupError as exc:
            missing.append((entry, str(exc)))
            continue
        nodes.append(Supervised(
            entry, params={**entry.get("params", {}), **params.get(entry["name"], {})},
            remaps={**entry.get("remaps", {}), **remaps.get(entry["name"], {})},
            max_restarts=int(entry.get("max_restarts", DEFAULT_MAX_RESTARTS))))
    for entry, why in missing:
        print(f"[bringup] not started: {entry['name']}: {why}")
    if not nodes:
        print("[bringup] no node of this graph is installed yet: nothing to run.")
        return 0

    log_dir = options.log_dir or Path(tempfile.mkdtemp(prefix="hrc_bringup_"))
    stop = {"signal": None}

    def on_signal(signum, _frame):
        stop["signal"] = signum

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    graph = Graph(log_dir, domain_id=options.domain, fastdds_profile=LEASE_PROFILE)
    exit_code = 0
    try:
        for node in nodes:
            proc = node.start(graph)
            print(f"[bringup] started {node.entry['name']} (pid {proc.pid}), "
                  f"log {proc.log_path}", flush=True)
        print(f"[bringup] profile {profile}: {len(nodes)} nodes up; Ctrl-C stops the graph",
              flush=True)
        exit_code = supervise(graph, nodes, stop, options.duration)
    finally:
        if stop["signal"] is not None:
            print(f"[bringup] {signal.Signals(stop['signal']).name}: stopping the graph",
                  flush=True)
        codes = graph.stop_all()
        for label, code in codes.items():
            print(f"[bringup] stopped {label} (exit {code})", flush=True)
    if missing:
        print(f"[bringup] {len(nodes)} of {len(entries)} nodes ran; not installed: "
              + ", ".join(e["name"] for e, _ in missing))
    return exit_code


if __name__ == "__main__":
    sys.exit(main())
