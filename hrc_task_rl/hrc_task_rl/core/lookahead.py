"""One-step lookahead on the in-process twin: the exact outcome of an action, not taken.

A yardstick's tool (``oracle_rollout``), never the live graph's: ``os.fork`` copies the whole
process — the PyBullet DIRECT client's memory, the human model's random stream, the motion
stack's planner state — so the child's ``env.step(action)`` is the step the parent would take
(the paired protocol's motion settings make a step bit-repeatable;
``tests/task_rl/test_lookahead.py`` checks that the parent, taking the previewed action, gets
the previewed outcome). The child sends the outcome through a pipe and leaves with
``os._exit``; the parent's state is untouched. POSIX only, and serial runs only
(``paired --workers 1``): forking a process whose other threads may hold locks (a Ray
worker's) is not safe.
"""

from __future__ import annotations

import os
import pickle
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StepPreview:
    """What one step would do.

    Attributes:
        achieved: the block reached the bin.
        reward: the step's reward (eq. (1)).
        replans: replanning requests during the step.
        contacts: robot-human contacts during the step.
        duration: scene seconds the step takes.
        terminated: the step would end the episode by picking enough blocks.
    """

    achieved: bool
    reward: float
    replans: int
    contacts: int
    duration: float
    terminated: bool


def preview_step(env, action: np.ndarray) -> StepPreview:
    """The outcome of ``env.step(action)`` from ``env``'s current state, which stays as it is.

    Raises:
        RuntimeError: the child process died or reported an error (its message included).
    """
    start = float(env.sim_time())
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: step, report, leave without running the parent's cleanups
        os.close(read)
        try:
            _, reward, terminated, _, info = env.step(np.asarray(action, dtype=np.float32))
            payload: object = StepPreview(
                achieved=bool(info["achieved"]), reward=float(reward),
                replans=int(info["replans"]), contacts=int(info["contacts"]),
                duration=float(info["sim_time"]) - start, terminated=bool(terminated))
        except BaseException as error:  # noqa: BLE001 - the parent raises it with context
            payload = f"{type(error).__name__}: {error}"
        data = pickle.dumps(payload)
        view = memoryview(data)
        while view:
            view = view[os.write(write, view):]
        os._exit(0)
    os.close(write)
    chunks = []
    with os.fdopen(read, "rb") as pipe:
        while chunk := pipe.read(1 << 16):
            chunks.append(chunk)
    _, status = os.waitpid(pid, 0)
    if not chunks:
        raise RuntimeError(f"lookahead child exited without an outcome (status {status})")
    payload = pickle.loads(b"".join(chunks))
    if isinstance(payload, str):
        raise RuntimeError(f"lookahead step failed in the child: {payload}")
    return payload
