"""The executor's view of the human arms: the observations, their prediction and sweep.

Per fresh observation (`observe`) it holds, as `HumanObstacles` passed to the checks as
arguments (the collision model's own state is set once per observation, for the planner):

- `checked`: the arms now, plus (``predict_arms``) the arms one control tick on
  (arm_prediction.swept_arms): what planning, the goal check, following and retreat targets
  are checked against;
- `ahead`: the arms swept ``horizon_ticks`` ticks ahead (copies about every tick): what the
  evasion rules (retreat trigger and score, approach stand, slow-down) look at;
- `after(k)`: the arms k ticks on (not swept; arm_prediction.arms_after), built on demand.

The velocity comes from the two latest distinct observations (older, newer).
"""

from __future__ import annotations

from hrc_domain.types import HumanArmsState

from .arm_prediction import _change, _comparable, obstacles_after, swept_obstacles_twice
from .obstacles import EMPTY, HumanObstacles

_UNKNOWN = object()  # `ArmsView._change` not computed yet


class ArmsView:
    """See the module doc.

    Args:
        control_period: seconds per control tick.
        max_human_speed: m/s, cap of the extrapolation.
        predict_arms: `checked` holds the arms one tick on as well.
        horizon_ticks: ticks the arms are swept ahead for `ahead` (>= 1).
    """

    def __init__(self, control_period: float, max_human_speed: float, predict_arms: bool,
                 horizon_ticks: int) -> None:
        self.control_period = control_period
        self.max_human_speed = max_human_speed
        self.predict_arms = predict_arms
        self.horizon_ticks = horizon_ticks
        self._observed: tuple[HumanArmsState | None, HumanArmsState | None] = (None, None)
        self.checked: HumanObstacles = EMPTY
        self.ahead: HumanObstacles = EMPTY
        self._after: list[HumanObstacles] = []
        self._newer_now: HumanObstacles = EMPTY
        self._change = None

    def clear(self) -> None:
        """No human arms are checked (`checked` empty) until the next observation."""
        self.checked = EMPTY

    def observe(self, arms: HumanArmsState) -> None:
        """A fresh observation: update the velocity estimate and every view."""
        older, newer = self._observed
        if newer is None or arms.stamp < newer.stamp:  # first one, or the clock restarted
            older, newer = None, arms
        elif arms.stamp > newer.stamp:
            older, newer = newer, arms
        self._observed = (older, newer)
        now = HumanObstacles.from_capsules(arms)
        period, ticks = self.control_period, self.horizon_ticks
        self.ahead, self.checked = swept_obstacles_twice(
            older, arms, now, (ticks * period, period), (ticks, 1 if self.predict_arms else 0),
            self.max_human_speed)
        # `after` extrapolates from the newer of the two kept observations (it is ``arms``
        # unless ``arms`` repeats its stamp).
        self._newer_now = now if newer is arms else HumanObstacles.from_capsules(newer)
        self._change = _UNKNOWN  # (the newer's velocity, computed when `after` asks)
        self._after = []

    def after(self, ticks: int) -> HumanObstacles:
        """The arms ``ticks`` (>= 1) control ticks after the newer observation (the observed
        arms without a velocity); built once per observation."""
        older, newer = self._observed
        if self._change is _UNKNOWN:
            self._change = _change(older, newer) if _comparable(older, newer) else None
        after = self._after
        while len(after) < ticks:
            after.append(obstacles_after(older, newer, self._newer_now,
                                         (len(after) + 1) * self.control_period,
                                         self.max_human_speed, change=self._change))
        return after[ticks - 1]
