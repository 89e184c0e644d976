"""Cross-process test: every custom message, a service call and an action goal over FastDDS.

The peer runs in a separate process (tests/foundation/interface_peer.py) on an isolated
ROS_DOMAIN_ID with localhost discovery; this process talks to it through `ros_peer`.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.graph

PEER = Path(__file__).with_name("interface_peer.py")


def sample_messages():
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import Point

    from hrc_interfaces.msg import (
        ArmCapsule,
        HumanArms,
        SimSafety,
        Skeleton,
        StepRecord,
        TaskObject,
        TaskObjectArray,
    )

    capsule = ArmCapsule(side=ArmCapsule.SIDE_RIGHT, kind=ArmCapsule.KIND_CYLINDER,
                         start=Point(x=0.5, y=0.1, z=0.1), end=Point(x=0.78, y=0.1, z=0.1),
                         radius=0.045)
    arms = HumanArms(source=HumanArms.SOURCE_PERCEPTION, capsules=[capsule, ArmCapsule(
        side=ArmCapsule.SIDE_LEFT, kind=ArmCapsule.KIND_SPHERE,
        start=Point(x=0.4, y=-0.2, z=0.1), end=Point(x=0.4, y=-0.2, z=0.1), radius=0.06)])
    arms.header.frame_id = "panda_link0"
    arms.header.stamp = Time(sec=12, nanosec=345)
    skeleton = Skeleton(layout="ZED_BODY_18",
                        keypoints=[Point(x=float(i), y=-float(i), z=0.5) for i in range(18)],
                        confidences=[i / 18.0 for i in range(18)])
    task = TaskObject(id=4, state=TaskObject.STATE_HELD)
    task.pose.position.x, task.pose.orientation.w = 0.55, 1.0
    tasks = TaskObjectArray(objects=[task, TaskObject(id=9, state=TaskObject.STATE_IN_BIN)])
    record = StepRecord(episode=3, step=5, seed=77, strategy="ppo", human_model="gaussian",
                        action_x=0.45, action_y=-0.12, task_id=4, goal_collision=True,
                        achieved=False, replans=2, reward=-1.5, min_distance=0.031, contacts=0)
    safety = SimSafety(tick_contacts=2, episode_contacts=1, episode_contact_ticks=3,
                       tick_min_distance=-0.002, episode_min_distance=float("inf"))
    safety.header.stamp = Time(sec=4, nanosec=33_333_333)
    safety.header.frame_id = "world"
    return [capsule, arms, skeleton, task, tasks, record, safety]


def test_every_message_type_service_and_action_cross_process(shm_guard, ros_graph, ros_peer):
    from rclpy.action import ActionClient
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from hrc_interfaces.action import ExecuteTask
    from hrc_interfaces.srv import GripperCommand, ResetEpisode

    peer_proc = ros_graph.start_command("interface_peer", [sys.executable, str(PEER)])
    qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
    node = ros_peer.node

    for sent in sample_messages():
        name = type(sent).__name__
        received = ros_peer.collect(type(sent), f"/peer/out/{name}", qos)
        pub = node.create_publisher(type(sent), f"/peer/in/{name}", qos)
        # Publish until the echo comes back: the first messages may precede discovery.
        ros_peer.wait_for(lambda pub=pub, sent=sent, received=received:
                          bool(received) or pub.publish(sent), 30,
                          lambda name=name, pub=pub: (
                              f"echo of {name} (domain {ros_peer.domain_id}, subscribers "
                              f"{pub.get_subscription_count()}, nodes {node.get_node_names()})"))
        assert received[0] == sent, f"{name} changed on the way: {received[0]} != {sent}"

    reset = node.create_client(ResetEpisode, "/peer/reset_episode")
    response = ros_peer.call(reset, ResetEpisode.Request(
        seed=40, num_blocks=3, num_to_pick=2, human_model="uniform", sigma=0.1))
    assert response.success
    assert response.message == "seed 40 model uniform"
    assert [t.id for t in response.tasks] == [0, 1, 2]
    assert [t.pose.position.x for t in response.tasks] == [40.0, 41.0, 42.0]

    gripper = node.create_client(GripperCommand, "/peer/gripper")
    response = ros_peer.call(gripper, GripperCommand.Request(command=GripperCommand.Request.CLOSE,
                                                             width=0.02))
    assert response.holding and response.held_id == 7 and response.message == "width 0.020"

    client = ActionClient(node, ExecuteTask, "/peer/execute_task")
    assert client.wait_for_server(timeout_sec=30)
    feedback = []
    goal = ExecuteTask.Goal(task_id=5)
    goal.target.x, goal.target.y, goal.target.z = 0.5, 0.25, 0.025
    send_future = client.send_goal_async(goal, feedback_callback=lambda f: feedback.append(
        f.feedback))
    ros_peer.wait_for(send_future.done, 15, "goal acceptance")
    goal_handle = send_future.result()
    assert goal_handle.accepted
    # Feedback first: rclpy's client drops the goal's feedback callback when the result
    # response is processed, so feedback taken after it (a loaded peer takes them together)
    # is lost. The server keeps the result until it is asked for.
    ros_peer.wait_for(lambda: len(feedback) == 3, 15, "all feedback")
    result_future = goal_handle.get_result_async()
    ros_peer.wait_for(result_future.done, 15, "action result")
    result = result_future.result().result
    assert result.success and result.replans == 3 and result.message == "task 5 done"
    assert result.ee_path_length == pytest.approx(0.775)
    assert [(f.phase, f.replans) for f in feedback] == [("phase0", 0), ("phase1", 1),
                                                         ("phase2", 2)]
    client.destroy()
    assert peer_proc.is_running(), "peer died during the exchange"
