"""A learned task planner: the probability that a block's pick-and-drop succeeds, per block.

Learned from the twin's exact outcomes (:mod:`hrc_task_rl.core.lookahead`): at each decision
of a training episode every accessible block is stepped once in a copy of the twin, and its
row of :mod:`~hrc_task_rl.core.block_features` is labelled with whether the block reached the
bin. A logistic regression over those rows (standardised, plus proximity terms
``exp(−d / PROXIMITY_SCALE)`` of the four human-distance features, L2-regularised, fitted by
L-BFGS: deterministic) is the model. The strategy, among the blocks the goal check finds free
now: with ``min_probability`` set, of those rated at least that likely to succeed, the one
nearest to where the human works (``hand_mean``: take a contested block while it is safe, and
keep the far ones for when the human covers the rest); else, or when none is rated that
high, the most likely one. The model is a one-step (γ = 0) action-value estimate, learned by
Monte-Carlo rollouts of the twin; it runs on the real robot from the perception topics, as
the features do.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from .block_features import FEATURE_NAMES, BlockFeatures
from .grid import ActionMap
from .strategies import free_blocks
from .types import GoalCheck

PROXIMITY_FEATURES = ("hand_now", "forearm_now", "hand_memory", "hand_mean")
PROXIMITY_SCALE = 0.10  # metres: an arm within ~10 cm of a block is what contests it
_HAND_MEAN = FEATURE_NAMES.index("hand_mean")


def design(rows: np.ndarray) -> np.ndarray:
    """(n, F) feature rows → (n, F + 4) model inputs (the rows and their proximity terms)."""
    rows = np.asarray(rows, dtype=np.float64)
    if rows.ndim != 2 or rows.shape[1] != len(FEATURE_NAMES):
        raise ValueError(f"rows must be (n, {len(FEATURE_NAMES)}), got {rows.shape}")
    index = [FEATURE_NAMES.index(name) for name in PROXIMITY_FEATURES]
    return np.hstack([rows, np.exp(-rows[:, index] / PROXIMITY_SCALE)])


@dataclass(frozen=True)
class SuccessModel:
    """Logistic regression on :func:`design` inputs.

    Attributes:
        mean, scale: (D,) standardisation of the inputs.
        weights: (D,) coefficients; bias: intercept.
        features: the feature names the rows were built with (checked on load).
        info: training provenance (seeds, samples, regularisation), free-form.
        min_probability: the strategy's confidence bar in (0, 1), or None (most likely
            block); chosen on validation seeds.
    """

    mean: np.ndarray
    scale: np.ndarray
    weights: np.ndarray
    bias: float
    features: tuple[str, ...] = FEATURE_NAMES
    info: dict | None = None
    min_probability: float | None = None

    def __post_init__(self) -> None:
        bar = self.min_probability
        if bar is not None and not 0.0 < bar < 1.0:
            raise ValueError(f"min_probability must be in (0, 1) or None, got {bar}")

    def with_min_probability(self, bar: float | None) -> SuccessModel:
        """The same model with another confidence bar."""
        return dataclasses.replace(self, min_probability=bar)

    def probability(self, rows: np.ndarray) -> np.ndarray:
        """(n,) probabilities that each row's pick-and-drop succeeds."""
        z = (design(rows) - self.mean) / self.scale @ self.weights + self.bias
        return 1.0 / (1.0 + np.exp(-z))

    @classmethod
    def fit(cls, rows: np.ndarray, achieved: np.ndarray, l2: float = 1e-2,
            info: dict | None = None) -> SuccessModel:
        """Fit on rows (n, F) and labels (n,) in {0, 1}; ``l2`` on the standardised weights."""
        x = design(rows)
        y = np.asarray(achieved, dtype=np.float64).reshape(-1)
        if len(y) != len(x) or len(y) < 2 or not np.isin(y, (0.0, 1.0)).all():
            raise ValueError("need >= 2 rows with labels in {0, 1}, one per row")
        mean, scale = x.mean(axis=0), x.std(axis=0)
        scale[scale < 1e-12] = 1.0
        xs = (x - mean) / scale

        def loss(theta):
            z = xs @ theta[:-1] + theta[-1]
            # log(1 + e^z) - y z, stable; mean over rows, plus the L2 term.
            value = np.mean(np.logaddexp(0.0, z) - y * z) + l2 * theta[:-1] @ theta[:-1]
            p = 1.0 / (1.0 + np.exp(-z))
            grad = np.append(xs.T @ (p - y) / len(y) + 2 * l2 * theta[:-1], np.mean(p - y))
            return value, grad

        result = minimize(loss, np.zeros(xs.shape[1] + 1), jac=True, method="L-BFGS-B")
        if not result.success:
            raise RuntimeError(f"the logistic regression did not converge: {result.message}")
        return cls(mean, scale, result.x[:-1], float(result.x[-1]), FEATURE_NAMES,
                   {**(info or {}), "l2": l2, "samples": int(len(y)),
                    "achieved_fraction": float(y.mean())})

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps({
            "features": list(self.features), "proximity_scale": PROXIMITY_SCALE,
            "mean": self.mean.tolist(), "scale": self.scale.tolist(),
            "weights": self.weights.tolist(), "bias": self.bias,
            "min_probability": self.min_probability, "info": self.info or {}},
            indent=1) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> SuccessModel:
        data = json.loads(Path(path).read_text())
        if tuple(data.get("features", ())) != FEATURE_NAMES:
            raise ValueError(f"{path}: features {data.get('features')} are not this code's "
                             f"{FEATURE_NAMES}")
        if data.get("proximity_scale") != PROXIMITY_SCALE:
            raise ValueError(f"{path}: proximity_scale {data.get('proximity_scale')} is not "
                             f"{PROXIMITY_SCALE}")
        arrays = [np.asarray(data[key], dtype=np.float64) for key in ("mean", "scale", "weights")]
        if len({a.shape for a in arrays}) != 1 or arrays[0].shape != (len(FEATURE_NAMES) + 4,):
            raise ValueError(f"{path}: mean/scale/weights must each have "
                             f"{len(FEATURE_NAMES) + 4} values")
        return cls(*arrays, float(data["bias"]), FEATURE_NAMES, data.get("info", {}),
                   data.get("min_probability"))


class LearnedStrategy:
    """Among the blocks accessible now, by the model (module doc; ties: lowest id); any
    remaining block when none is accessible (the env then holds, as for logical).

    Args:
        actions: action ↔ table mapping.
        goal_check: the env's goal check.
        model: a :class:`SuccessModel` or the path of its JSON.
        features: the per-block features (its memory restarts at ``reset``).
    """

    name = "learned"

    def __init__(self, actions: ActionMap, goal_check: GoalCheck, model,
                 features: BlockFeatures) -> None:
        self.actions, self.goal_check = actions, goal_check
        self.model = model if isinstance(model, SuccessModel) else SuccessModel.load(model)
        self.features = features
        self._steps = 0

    def reset(self, seed: int | None = None) -> None:
        self.features.reset()
        self._steps = 0

    def act(self, view) -> np.ndarray:
        self.features.observe(view.arms)
        steps, self._steps = self._steps, self._steps + 1
        if not view.blocks:
            return np.zeros(2, dtype=np.float32)
        free = free_blocks(view, self.goal_check)
        if not free:
            return self.actions.to_action(view.blocks[0].position[:2])
        rows = self.features.rows(free, view.arms, steps)
        probability = self.model.probability(rows)
        index = int(np.argmax(probability))
        bar = self.model.min_probability
        if bar is not None and (probability >= bar).any():
            confident = np.flatnonzero(probability >= bar)
            index = int(confident[np.argmin(rows[confident, _HAND_MEAN])])
        return self.actions.to_action(free[index].position[:2])
