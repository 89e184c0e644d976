"""Hand-written collaborators for HrcEnv unit tests: a static scene and a scripted executor.

They pin the env's own semantics; the registered ids over the real hrc_sim World and hrc_motion
executor are tested separately (test_env_ids.py).
"""

from __future__ import annotations

import numpy as np
from hrc_domain.types import Block, Capsule, CapsuleKind, HumanArmsState, Side
from hrc_task_rl.core.env import HrcEnv
from hrc_task_rl.core.types import TaskOutcome

ARM_OVER_CENTRE = (
    Capsule(Side.RIGHT, CapsuleKind.CYLINDER, (0.50, 0.0, 0.1), (0.78, 0.0, 0.1), 0.045),
    Capsule(Side.RIGHT, CapsuleKind.SPHERE, (0.50, 0.0, 0.1), (0.50, 0.0, 0.1), 0.06),
)


class StaticWorld:
    """Seeded block layout on a 4×3 lattice with jitter; arms fixed; blocks leave when picked."""

    def __init__(self, arms=ARM_OVER_CENTRE) -> None:
        self.arms = HumanArmsState(0.0, arms)
        self.blocks: dict[int, Block] = {}
        self.resets: list[int] = []

    def reset(self, seed: int) -> None:
        rng = np.random.default_rng(seed)
        self.resets.append(seed)
        xs, ys = np.meshgrid(np.linspace(0.34, 0.66, 4), np.linspace(-0.28, 0.28, 3))
        jitter = rng.uniform(-0.01, 0.01, size=(12, 2))
        self.blocks = {i: Block(i, (x + jx, y + jy, 0.025)) for i, (x, y, (jx, jy))
                       in enumerate(zip(xs.ravel(), ys.ravel(), jitter))}

    def remaining_blocks(self):
        return tuple(self.blocks[i] for i in sorted(self.blocks))

    def human_arms(self):
        return self.arms


class ScriptedExecutor:
    """Achieves every task with one replan, except blocks named in ``fail`` (goal collision)
    or ``fault`` (the executor raised: a fault outcome)."""

    def __init__(self, world: StaticWorld, fail=(), fault=()) -> None:
        self.world, self.fail, self.fault = world, set(fail), set(fault)
        self.executed: list[int] = []
        self.held = 0.0

    def execute(self, block: Block) -> TaskOutcome:
        self.executed.append(block.id)
        if block.id in self.fault:
            return TaskOutcome(False, message="executor error: simulated", fault=True)
        if block.id in self.fail:
            return TaskOutcome(False, goal_collision=True, replans=0, min_distance=0.05)
        self.world.blocks.pop(block.id)
        return TaskOutcome(True, replans=1, min_distance=0.2, contacts=0)

    def hold(self, duration: float) -> bool:
        self.held += duration
        return True


def make_scripted_env(fail=(), fault=(), **kwargs) -> HrcEnv:
    world = StaticWorld()
    return HrcEnv(world, ScriptedExecutor(world, fail, fault), **kwargs)
