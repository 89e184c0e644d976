"""A peer process for the cross-process interface test and the latency bench.

Echoes every custom message type from /peer/in/<Type> to /peer/out/<Type>, serves
/peer/reset_episode (ResetEpisode) and /peer/gripper (GripperCommand) with responses derived from
the request, and runs the /peer/execute_task action (ExecuteTask) publishing `feedback_count`
feedback messages before succeeding. Run: python interface_peer.py [--feedback N]
"""

from __future__ import annotations

import argparse

import rclpy
from rclpy.action import ActionServer
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from hrc_interfaces.action import ExecuteTask
from hrc_interfaces.msg import (
    ArmCapsule,
    HumanArms,
    SimSafety,
    Skeleton,
    StepRecord,
    TaskObject,
    TaskObjectArray,
)
from hrc_interfaces.srv import GripperCommand, ResetEpisode

MESSAGE_TYPES = (ArmCapsule, HumanArms, SimSafety, Skeleton, StepRecord, TaskObject,
                 TaskObjectArray)
RELIABLE = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)


class InterfacePeer(Node):
    def __init__(self, feedback_count: int) -> None:
        super().__init__("interface_peer")
        self.feedback_count = feedback_count
        self._echo_pubs = {}
        for msg_type in MESSAGE_TYPES:
            name = msg_type.__name__
            self._echo_pubs[name] = self.create_publisher(msg_type, f"/peer/out/{name}", RELIABLE)
            self.create_subscription(msg_type, f"/peer/in/{name}",
                                     self._echo_pubs[name].publish, RELIABLE)
        self.create_service(ResetEpisode, "/peer/reset_episode", self._on_reset)
        self.create_service(GripperCommand, "/peer/gripper", self._on_gripper)
        self._action = ActionServer(self, ExecuteTask, "/peer/execute_task", self._on_execute)
        self.get_logger().info("interface peer ready")

    def _on_reset(self, request, response):
        response.success = request.num_to_pick <= request.num_blocks
        response.message = f"seed {request.seed} model {request.human_model}"
        for i in range(request.num_blocks):
            task = TaskObject(id=i, state=TaskObject.STATE_ON_TABLE)
            task.pose.position.x = float(request.seed) + i
            response.tasks.append(task)
        return response

    def _on_gripper(self, request, response):
        response.success = True
        response.holding = request.command == GripperCommand.Request.CLOSE
        response.held_id = 7 if response.holding else -1
        response.message = f"width {request.width:.3f}"
        return response

    def _on_execute(self, goal_handle):
        goal = goal_handle.request
        for i in range(self.feedback_count):
            feedback = ExecuteTask.Feedback(phase=f"phase{i}", replans=i)
            goal_handle.publish_feedback(feedback)
        goal_handle.succeed()
        return ExecuteTask.Result(
            success=True, goal_collision=False, replans=self.feedback_count,
            ee_path_length=goal.target.x + goal.target.y + goal.target.z,
            duration=float(goal.task_id), message=f"task {goal.task_id} done")


def main(args=None) -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--feedback", type=int, default=3)
    options, ros_argv = parser.parse_known_args()
    rclpy.init(args=ros_argv)
    node = InterfacePeer(options.feedback)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
