"""Bring up the hrc node graph from launch_scripts/graph.yaml, each node a separate process.

Usage:
  python launch_scripts/hrc_bringup.py [--profile sim|real] [--duration S] [--demo]

Every node is started the way `ros2 run` starts it (ament index -> lib/<pkg>/<exe>) with its
package's installed config YAML. Nodes whose executable is not installed yet are reported and
skipped, never faked. Ctrl-C / SIGTERM stops the whole graph (SIGINT to each process group, then
SIGTERM, then SIGKILL); a node that dies is reported with its exit code and the rest are stopped.
"""

from __future__ import annotations

import argparse
import signal
import sys
import tempfile
import time
from pathlib import Path

import yaml
from hrc_graph import Graph, find_executable

HERE = Path(__file__).resolve().parent


def load_graph(path: Path, profile: str) -> list[dict]:
    """The node entries of `path` that run in `profile`."""
    spec = yaml.safe_load(path.read_text())
    nodes = spec.get("nodes") if isinstance(spec, dict) else None
    if not isinstance(nodes, list):
        raise ValueError(f"{path}: expected a top-level 'nodes' list")
    selected = []
    for entry in nodes:
        missing = {"name", "package", "executable"} - set(entry)
        if missing:
            raise ValueError(f"{path}: node entry {entry} lacks {sorted(missing)}")
        if profile in entry.get("profiles", ["sim", "real"]):
            selected.append(entry)
    return selected


def config_files(entry: dict) -> list[str]:
    """Installed config files of a node entry (share/<pkg>/config/<file>)."""
    from ament_index_python.packages import get_package_share_directory

    share = Path(get_package_share_directory(entry["package"])) / "config"
    return [str(share / name) for name in entry.get("config", []) if (share / name).exists()]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--graph", type=Path, default=HERE / "graph.yaml")
    parser.add_argument("--profile", choices=("sim", "real"), default="sim")
    parser.add_argument("--duration", type=float, default=0.0,
                        help="stop after this many seconds (0 = run until Ctrl-C)")
    parser.add_argument("--demo", action="store_true",
                        help="the `make run` job: bring the graph up for a short seeded run")
    parser.add_argument("--log-dir", type=Path, default=None)
    options = parser.parse_args(argv)
    if options.demo and not options.duration:
        options.duration = 20.0

    entries = load_graph(options.graph, options.profile)
    runnable, missing = [], []
    for entry in entries:
        try:
            find_executable(entry["package"], entry["executable"])
            runnable.append(entry)
        except LookupError as exc:
            missing.append((entry, str(exc)))
    for entry, why in missing:
        print(f"[bringup] not started: {entry['name']}: {why}")
    if not runnable:
        print("[bringup] no node of this graph is installed yet: nothing to run.")
        return 0

    log_dir = options.log_dir or Path(tempfile.mkdtemp(prefix="hrc_bringup_"))
    stop = {"signal": None}

    def on_signal(signum, _frame):
        stop["signal"] = signum

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    graph = Graph(log_dir)
    exit_code = 0
    try:
        for entry in runnable:
            proc = graph.start(entry["package"], entry["executable"], name=entry["name"],
                               param_files=config_files(entry), label=entry["name"])
            print(f"[bringup] started {entry['name']} (pid {proc.pid}), log {proc.log_path}")
        deadline = time.monotonic() + options.duration if options.duration else None
        while stop["signal"] is None and (deadline is None or time.monotonic() < deadline):
            dead = graph.wait_any_exit(0.2)
            if dead is not None:
                print(f"[bringup] {dead.label} exited with code {dead.poll()}; stopping the "
                      f"graph. Last log lines:\n{dead.log_text()[-2000:]}")
                exit_code = 1
                break
    finally:
        codes = graph.stop_all()
        for label, code in codes.items():
            print(f"[bringup] stopped {label} (exit {code})")
    if missing:
        print(f"[bringup] {len(runnable)} of {len(entries)} nodes ran; not installed yet: "
              + ", ".join(e["name"] for e, _ in missing))
    return exit_code


if __name__ == "__main__":
    sys.exit(main())
