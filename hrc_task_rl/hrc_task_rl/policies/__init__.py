"""Shipped task-planner policies (SB3 zips) and how they were made (README.md here)."""

from __future__ import annotations

from pathlib import Path

POLICY_DIR = Path(__file__).resolve().parent
DEFAULT_POLICY = "ppo_hrc.zip"


def default_policy_path() -> Path:
    """The shipped PPO policy (see README.md beside it for the command, seed and numbers)."""
    return POLICY_DIR / DEFAULT_POLICY


__all__ = ["POLICY_DIR", "DEFAULT_POLICY", "default_policy_path"]
