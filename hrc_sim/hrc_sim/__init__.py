"""PyBullet human-robot collaboration world and the sim node standing in for a Panda.

Public API (imported lazily, so ``import hrc_sim`` does not load PyBullet):
``World``, ``SafetyStats``, ``VisualState``, ``CameraWorker``, ``CameraConfig``,
``SceneConfig``, the human motion models (``make_human_model``, ``GaussianModel``,
``UniformModel``, ``StaticModel``, ``ReplayModel``, ``HumanMotionModel``) and
``TrajectoryFollower``.
"""

from importlib import import_module

_EXPORTS = {
    "World": "core.world", "SafetyStats": "core.safety", "VisualState": "core.world",
    "CameraWorker": "core.render_worker", "CameraConfig": "core.camera",
    "SceneConfig": "core.scene", "make_human_model": "core.human_motion",
    "GaussianModel": "core.human_motion", "UniformModel": "core.human_motion",
    "StaticModel": "core.human_motion", "ReplayModel": "core.human_motion",
    "HumanMotionModel": "core.human_motion", "TrajectoryFollower": "core.trajectory",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'hrc_sim' has no attribute '{name}'")
    return getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
