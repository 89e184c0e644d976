"""A measured state just past a joint limit never makes the executor send a target beyond it."""

from __future__ import annotations

import numpy as np
from hrc_domain.panda import Q_HOME, Q_MAX, Q_MIN, QD_MAX
from hrc_motion.core.waypoints import per_tick_waypoints


def test_waypoints_from_a_clipped_start_stay_within_the_limits():
    # A measured joint 0.01 rad past its upper limit (physics overshoot), path to the interior.
    q_now = np.array(Q_HOME, dtype=float)
    q_now[3] = Q_MAX[3] + 0.01
    goal = np.array(Q_HOME, dtype=float)
    goal[3] = Q_MAX[3] - 0.005  # just inside, while joint 0 makes the move take many ticks
    goal[0] = 0.5
    max_step = np.asarray(QD_MAX) * 0.5 / 30.0
    unclipped = per_tick_waypoints(np.vstack([q_now, goal]), max_step)
    assert np.any(unclipped > Q_MAX)  # what the executor sent before
    waypoints = per_tick_waypoints(np.vstack([np.clip(q_now, Q_MIN, Q_MAX), goal]), max_step)
    assert np.all(waypoints <= Q_MAX) and np.all(waypoints >= Q_MIN)
    np.testing.assert_allclose(waypoints[-1], goal)
