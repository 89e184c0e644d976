"""Shipped task-planner policies (SB3 zips) and how they were made (README.md here)."""

from __future__ import annotations

import json
from pathlib import Path

POLICY_DIR = Path(__file__).resolve().parent
DEFAULT_POLICY = "ppo_hrc.zip"


def default_policy_path() -> Path:
    """The shipped PPO policy (see README.md beside it for the command, seed and numbers)."""
    return POLICY_DIR / DEFAULT_POLICY


def model_observation(path) -> tuple[str, ...]:
    """The extra observation layers (``core.observation``) a PPO zip acts on.

    Read from ``<zip stem>.json`` beside it (``{"observation": [...]}``, how shipped zips say
    it), else from its training run's ``config.json`` (beside the zip or its ``checkpoints/``
    folder: the env id's layers, or ``env_kwargs["observation"]``); none of them: the paper's
    grid, ``()``.
    """
    import hrc_task_rl

    model = Path(path)
    sidecar = model.with_suffix(".json")
    if sidecar.is_file():
        return _layers(json.loads(sidecar.read_text()).get("observation", ()))
    for folder in (model.parent, model.parent.parent):
        config = folder / "config.json"
        if config.is_file():
            run = json.loads(config.read_text())
            layers = run.get("env_kwargs", {}).get("observation")
            if layers is None:
                layers = hrc_task_rl.OBSERVATIONS.get(run.get("env_id"), ())
            return _layers(layers)
    return ()


def _layers(layers) -> tuple[str, ...]:
    return tuple(v for v in layers.split(",") if v) if isinstance(layers, str) else tuple(layers)


__all__ = ["POLICY_DIR", "DEFAULT_POLICY", "default_policy_path", "model_observation"]
