"""How long an existing node takes to discover a node that joins later (FastDDS, localhost).

A watcher node in this process polls its graph every 20 ms while N short-lived
node processes start one after another, each with one publisher; per join it records when the
watcher first counts the joiner's publisher and when it first lists the joiner's node name
(seconds from the joiner's process start, Python start-up included, ~0.2 s).

    python bench/discovery.py                       # launch_scripts/fastdds_discovery.xml
    python bench/discovery.py --profile none        # FastDDS defaults (3 s announcements)

The profile (FASTRTPS_DEFAULT_PROFILES_FILE) applies to the watcher and the joiners alike;
FastDDS reads it once per process, so each setting needs its own run of this script.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "launch_scripts"))

from hrc_graph import DISCOVERY_PROFILE, PROFILES_VARIABLE  # noqa: E402

JOINER = """
import sys, time, rclpy
from std_msgs.msg import Header
rclpy.init()
node = rclpy.create_node("late_joiner", namespace="/bench")
node.create_publisher(Header, "/bench/late_topic", 10)
time.sleep(float(sys.argv[1]))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--joins", type=int, default=10)
    parser.add_argument("--lifetime", type=float, default=5.0,
                        help="seconds each joiner lives (its discovery must happen within)")
    parser.add_argument("--profile", default=str(DISCOVERY_PROFILE),
                        help="FastDDS XML profile, or 'none' for FastDDS's defaults")
    parser.add_argument("--domain", type=int, default=77)
    args = parser.parse_args()

    if args.profile == "none":
        os.environ.pop(PROFILES_VARIABLE, None)
    else:
        os.environ[PROFILES_VARIABLE] = args.profile
    import rclpy

    # Graph queries need no spinning (rmw's own thread keeps the graph); a plain context, as a
    # SpinningNode would fill in the discovery profile for "none".
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=args.domain)
    node = rclpy.create_node("discovery_watcher", context=context)
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain))
    rows = []
    try:
        for _ in range(args.joins):
            start = time.monotonic()
            joiner = subprocess.Popen([sys.executable, "-c", JOINER, str(args.lifetime)], env=env)
            publisher = name = None
            while joiner.poll() is None:
                elapsed = time.monotonic() - start
                if publisher is None and node.count_publishers("/bench/late_topic"):
                    publisher = elapsed
                if name is None and ("late_joiner", "/bench") in (
                        node.get_node_names_and_namespaces()):
                    name = elapsed
                time.sleep(0.02)
            rows.append((publisher, name))
    finally:
        node.destroy_node()
        context.try_shutdown()

    print(f"profile: {args.profile}; {args.joins} joins of {args.lifetime:.1f} s each")
    print(f"{'join':>5}{'publisher s':>13}{'node name s':>13}")
    for k, (publisher, name) in enumerate(rows):
        print(f"{k:>5}" + "".join(f"{'never':>13}" if v is None else f"{v:>13.2f}"
                                  for v in (publisher, name)))
    found = sorted(v for _, v in rows if v is not None)
    if found:
        print(f"node name found in {len(found)} of {len(rows)} joins: median "
              f"{found[len(found) // 2]:.2f} s, max {found[-1]:.2f} s")


if __name__ == "__main__":
    main()
