"""Run a node's ``main()`` (a module, or python -c code) with cProfile in every thread.

The merged stats are written at exit.

    python bench/node_profile.py OUT.prof hrc_sim.ros.sim_node --ros-args -p clock_mode:=sync
    python bench/node_profile.py OUT.prof -c "import hrc_sim.ros.sim_node as m; m.main()" ...
    python -c "import pstats; pstats.Stats('OUT.prof').sort_stats('tottime').print_stats(30)"

cProfile alone sees the main thread only; the motion server runs its control loop in an
executor pool thread and sim_node its services in a thread of their own, so every thread
started after this gets a profile of its own (``threading.Thread.run`` is wrapped), and the
stats of all of them are merged when ``main()`` returns (a node returns on SIGINT). Times are
each thread's CPU time (``time.thread_time``: a wait costs nothing, a preempted call nothing
extra); the profiler roughly doubles the cost of Python-level calls: read shares.
``bench/env_step.py --profile-nodes DIR`` starts the graph's nodes this way.
"""

from __future__ import annotations

import cProfile
import pstats
import sys
import threading
import time


def main() -> None:
    if len(sys.argv) < 3:
        raise SystemExit(__doc__)
    out, module = sys.argv[1], sys.argv[2]
    if module == "-c":  # like python -c CODE [args]
        code, sys.argv = sys.argv[3], ["-c", *sys.argv[4:]]
    else:
        code, sys.argv = f"import {module} as m\nm.main()", [module, *sys.argv[3:]]
    profiles: list[cProfile.Profile] = []
    lock = threading.Lock()
    run = threading.Thread.run

    def profiled_run(self) -> None:
        profile = cProfile.Profile(time.thread_time)
        with lock:
            profiles.append(profile)
        profile.enable()
        try:
            run(self)
        finally:
            profile.disable()

    threading.Thread.run = profiled_run
    main_profile = cProfile.Profile(time.thread_time)
    main_profile.enable()
    try:
        exec(compile(code, "<node>", "exec"), {"__name__": "__main__"})
    finally:
        main_profile.disable()
        stats = pstats.Stats(main_profile)
        with lock:
            for profile in profiles:
                stats.add(profile)
        stats.dump_stats(out)


if __name__ == "__main__":
    main()
