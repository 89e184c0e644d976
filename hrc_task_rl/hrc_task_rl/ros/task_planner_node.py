"""task_planner: runs a task-picking strategy (PPO or a baseline) in the live ROS graph.

Episodes run back to back through :class:`~hrc_task_rl.ros.ros_env.HrcRosEnv` (reset via
``/sim/reset_episode``, one ``/motion/execute_task`` goal per step, a ``/motion/stand_by`` goal
for the wait after an occupied goal) and every step is published as a StepRecord on
``/task_planner/steps``. With ``episodes > 0`` the node exits after that many
(exit code 0; 1 when the graph was not there or an episode failed), with 0 it runs until stopped.
Before the first episode it waits up to ``startup_timeout`` seconds for the sim's reset service
and the motion server's actions, saying which one it is waiting for.
"""

from __future__ import annotations

import sys
import threading

import rclpy
from hrc_domain.startup import cell_from_parameter, exit_on_bad_configuration
from hrc_motion.ros.executors import MultiThreadedExecutor
from rcl_interfaces.msg import SetParametersResult
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.task import Future

from hrc_interfaces.msg import StepRecord

from ..core.observation import validate_layers
from ..core.rollout import run_episode, summarise
from ..core.strategies import STRATEGY_NAMES, make_strategy
from ..policies import default_policy_path, model_observation
from . import conversions
from .ros_env import SOURCES, HrcRosEnv


class TaskPlannerNode(Node):
    """Runs ``strategy`` for ``episodes`` episodes from seed ``seed`` (episode k: seed + k)."""

    def __init__(self) -> None:
        super().__init__("task_planner")
        self.declare_parameter("strategy", "ppo")
        self.declare_parameter("model_path", "")
        self.declare_parameter("episodes", 0)
        self.declare_parameter("seed", 0)
        self.declare_parameter("source", "sim")
        self.declare_parameter("num_blocks", 12)
        self.declare_parameter("num_to_pick", 6)
        self.declare_parameter("max_steps", 20)
        self.declare_parameter("human_model", "gaussian")
        self.declare_parameter("sigma", 0.0)
        self.declare_parameter("resample_period", 0.0)
        self.declare_parameter("occupied_hold", 1.0)
        self.declare_parameter("arm_marking", "footprint")
        self.declare_parameter("goal_check", "motion")
        self.declare_parameter("inflation", 0.02)
        # Extra observation layers (core/observation.py), comma-separated; "auto": those the
        # PPO model was trained with (none for a baseline).
        self.declare_parameter("observation", "auto")
        self.declare_parameter("startup_timeout", 60.0)
        self.declare_parameter("timeout", 30.0)
        self.declare_parameter("task_timeout", 300.0)
        self.declare_parameter("cell_file", "")
        params = {name: self.get_parameter(name).value for name in (
            "strategy", "model_path", "episodes", "seed", "source", "num_blocks", "num_to_pick",
            "max_steps", "human_model", "sigma", "resample_period", "occupied_hold",
            "arm_marking", "goal_check", "inflation", "startup_timeout", "timeout",
            "task_timeout", "observation", "cell_file")}
        if params["strategy"] not in STRATEGY_NAMES:
            raise ValueError(f"strategy must be one of {STRATEGY_NAMES}, got "
                             f"{params['strategy']!r}")
        if params["source"] not in SOURCES:
            raise ValueError(f"source must be one of {sorted(SOURCES)}")
        if params["episodes"] < 0 or params["seed"] < 0:
            raise ValueError("episodes and seed must be >= 0")
        self.params = params
        self.add_on_set_parameters_callback(self._on_set_parameters)
        human_params = {k: params[k] for k in ("sigma", "resample_period") if params[k] > 0}
        model = None
        if params["strategy"] == "ppo":
            model = params["model_path"] or str(default_policy_path())
        observation = (model_observation(model) if model is not None else ()
                       ) if params["observation"] == "auto" else validate_layers(
                           params["observation"])

        self.env = HrcRosEnv(
            self, source=params["source"], num_blocks=params["num_blocks"],
            human_model=params["human_model"], human_params=human_params,
            num_to_pick=params["num_to_pick"], max_steps=params["max_steps"],
            arm_marking=params["arm_marking"], occupied_hold=params["occupied_hold"],
            timeout=params["timeout"], task_timeout=params["task_timeout"],
            goal_check=params["goal_check"], inflation=params["inflation"],
            observation=observation, scene=cell_from_parameter(params["cell_file"]))
        self.strategy = make_strategy(params["strategy"], self.env.task.actions,
                                      self.env.goal_check, seed=params["seed"], model=model)
        self.finished = Future()
        self.exit_code = 0

        self.steps_pub = self.create_publisher(StepRecord, "/task_planner/steps", 10)
        # The episode loop blocks on the env's events while the executor (another thread)
        # runs the callbacks that set them; daemon, so a stop never waits for a long task.
        self._stop = threading.Event()
        self._worker = threading.Thread(target=self._run, name="episodes", daemon=True)

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        # Every parameter shapes the env and strategy built at start: changing one mid-run
        # would silently desynchronise them, so changes are refused with the reason.
        names = ", ".join(p.name for p in parameters)
        return SetParametersResult(
            successful=False,
            reason=f"task_planner parameters are read at start ({names}): restart the node")

    def start(self) -> None:
        """Start the episode loop (call once the node is added to a spinning executor)."""
        self._worker.start()

    # ------------------------------------------------------------------ the episode loop
    def _run(self) -> None:
        try:
            if self._wait_for_graph():
                self._run_episodes()
            else:
                self.exit_code = 1
        except Exception as exc:  # noqa: BLE001 - any failure ends the run with a clear log
            self.get_logger().error(f"stopping: {type(exc).__name__}: {exc}")
            self.exit_code = 1
        finally:
            # The step records are what evaluation bags hold: the last one must reach every
            # matched reader before the process exits (bounded: a dead reader cannot ack).
            self.steps_pub.wait_for_all_acked(Duration(seconds=2.0))
            self.finished.set_result(self.exit_code)

    def _wait_for_graph(self) -> bool:
        deadline = self.params["startup_timeout"]
        waited = 0.0
        while waited < deadline and not self._stop.is_set():
            missing = [m for m in (self.env.world.missing(), self.env.executor.missing()) if m]
            if not missing:
                return True
            if waited % 5.0 < 1e-6:
                self.get_logger().info("waiting for " + " and ".join(missing))
            self._stop.wait(1.0)
            waited += 1.0
        self.get_logger().error(f"gave up after {deadline:.0f} s: the sim or motion server "
                                "is not running on this ROS_DOMAIN_ID")
        return False

    def _run_episodes(self) -> None:
        p = self.params
        episode = 0
        summaries = []
        while (p["episodes"] == 0 or episode < p["episodes"]) and not self._stop.is_set():
            seed = p["seed"] + episode

            def publish(step, action, info, reward, episode=episode, seed=seed):
                self.steps_pub.publish(conversions.step_record(
                    self.env.last_result, self.env.task.actions.to_xy(action),
                    episode=episode, step=step, seed=seed, strategy=self.strategy.name,
                    human_model=p["human_model"], stamp=self.get_clock().now().to_msg()))

            summary = run_episode(self.env, self.strategy, seed, on_step=publish)
            summaries.append(summary)
            self.get_logger().info(
                f"episode {episode} (seed {seed}, {self.strategy.name}): picked "
                f"{summary.picked} in {summary.steps} steps, failures {summary.failures}, "
                f"replans {summary.replans}, contacts {summary.contacts}, "
                f"faults {summary.faults}")
            episode += 1
        if summaries:
            totals = summarise(summaries)
            self.get_logger().info(
                f"{len(summaries)} episodes: failures {totals['failures_mean']:.2f} ± "
                f"{totals['failures_std']:.2f}, replans {totals['replans_mean']:.2f} ± "
                f"{totals['replans_std']:.2f}")

    def destroy_node(self) -> None:
        self._stop.set()
        super().destroy_node()


def main(args=None) -> None:
    rclpy.init(args=args)
    code = 0
    node = None
    executor = MultiThreadedExecutor(num_threads=4)
    try:
        with exit_on_bad_configuration("task_planner", ParameterException, FileNotFoundError):
            node = TaskPlannerNode()
        executor.add_node(node)
        node.start()
        # Not spin_until_future_complete: each of its spin_once calls adds a done-callback to
        # the future, which then grows for as long as the run lasts (docs/reliability.md, soak).
        while not node.finished.done():
            executor.spin_once(timeout_sec=0.1)
        code = node.exit_code
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    sys.exit(code)


if __name__ == "__main__":
    main()
