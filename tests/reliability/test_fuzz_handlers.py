"""Bad input, in-process: hundreds of hypothesis examples per interface through the nodes' own
handlers (the callbacks rclpy would call), without DDS.

Every node is built in this process on a claimed test domain (nothing spins it: the handlers are
called directly with each example). For each subscribed topic, service and action goal the
property is: a bad input is refused — a service answers ``success`` false with a message, a goal
gets a non-empty error, a topic message is dropped — no exception escapes the handler (in a
spinning node it would kill the process), and the node's state is exactly what it was (sim time,
joint state, task list, known blocks, arms, safety history). Arbitrary inputs (``any_*``) may be
accepted, but never raise. The DDS path is proven with smaller samples in test_fuzz_*_graph.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import rclpy
from fuzz_inputs import (
    Tally,
    any_float,
    any_stamp,
    bad_camera_info,
    bad_goal,
    bad_gripper,
    bad_human_arms,
    bad_image,
    bad_joint_state,
    bad_reset,
    bad_sim_safety,
    bad_skeleton,
    bad_stand_by,
    bad_task_list,
    bad_trajectory,
    skeleton,
    task_object,
    trajectory,
)
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion
from hrc_domain.panda import ARM_JOINT_NAMES, Q_HOME
from hrc_domain.skeleton import BODY_18_NAMES
from hrc_graph import claimed_domain
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.parameter import Parameter
from sensor_msgs.msg import CameraInfo, JointState
from std_msgs.msg import Header

from hrc_interfaces.msg import TaskObjectArray
from hrc_interfaces.srv import GripperCommand, ResetEpisode

EXAMPLES = 200
FUZZ = settings(max_examples=EXAMPLES, deadline=None, database=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow, HealthCheck.data_too_large])
TALLY = Tally()


@pytest.fixture(scope="module", autouse=True)
def ros_context():
    """The default rclpy context on a claimed test domain (the node classes use it).

    ``task_wait:=0``: the motion server answers an unknown task id at once instead of waiting
    for a task list that might still bring it (what makes hundreds of examples affordable).
    """
    with claimed_domain() as domain:
        rclpy.init(args=["--ros-args", "-p", "task_wait:=0.0"], domain_id=domain)
        try:
            yield
        finally:
            rclpy.try_shutdown()
            print("\n" + TALLY.table())


def tried(interface: str, minimum: int = EXAMPLES // 2) -> None:
    count = TALLY.count(interface)
    print(f"{interface}: {count} distinct inputs")
    assert count >= minimum, f"only {count} distinct inputs tried on {interface}"


# ================================================================================== sim_node
@pytest.fixture(scope="module")
def sim():
    from hrc_sim.ros.sim_node import SimNode

    node = SimNode(parameter_overrides=[
        Parameter("clock_mode", value="sync"), Parameter("camera_rate", value=0.0),
        Parameter("markers_rate", value=0.0)])
    try:
        yield node
    finally:
        node.destroy_node()


def sim_state(node) -> tuple:
    world = node.world
    return (node.stamp_ns, node._episode_start_tick, world.time,
            tuple(world.joint_positions()), tuple(world._desired_now()),
            world.trajectory_active(), world.held_block(), world._finger_target,
            tuple((b.id, tuple(b.position), b.yaw, int(b.state)) for b in world.all_blocks()))


@FUZZ
@given(msg=bad_trajectory())
def test_sim_drops_bad_trajectories_without_moving(sim, msg):
    TALLY.add("sim_node /arm_controller/joint_trajectory", msg)
    before = sim_state(sim)
    sim._on_trajectory(msg)
    assert sim_state(sim) == before  # not acknowledged (no tick), no new target


def test_sim_trajectory_inputs_counted_and_valid_one_still_works(sim):
    tried("sim_node /arm_controller/joint_trajectory")
    before = sim.stamp_ns
    sim._on_trajectory(trajectory([list(Q_HOME)], [0.1]))
    assert sim.stamp_ns == before + sim._period_ns  # a valid command acknowledges the tick


@FUZZ
@given(stamp=any_stamp)
def test_sim_ignores_tick_acks_for_other_states(sim, stamp):
    TALLY.add("sim_node /sim/tick_ack", stamp)
    before = sim_state(sim)
    if stamp.sec * 10**9 + stamp.nanosec == sim.stamp_ns:
        return
    sim._on_tick_ack(Header(stamp=stamp))
    assert sim_state(sim) == before


@FUZZ
@given(request=bad_gripper())
def test_sim_refuses_bad_gripper_commands(sim, request):
    TALLY.add("sim_node /gripper/command", request)
    before = sim_state(sim)
    response = sim._on_gripper(request, GripperCommand.Response())
    assert not response.success and response.message
    assert not response.holding and response.held_id == -1
    assert sim_state(sim) == before


@FUZZ
@given(request=bad_reset())
def test_sim_refuses_bad_resets_and_keeps_the_episode(sim, request):
    TALLY.add("sim_node /sim/reset_episode", request)
    before = sim_state(sim)
    response = sim._on_reset(request, ResetEpisode.Response())
    assert not response.success, f"accepted {request}: {response.message}"
    assert response.message and not response.tasks
    assert sim_state(sim) == before


def test_sim_counts_and_still_serves(sim):
    for name in ("/sim/tick_ack", "/gripper/command", "/sim/reset_episode"):
        tried(f"sim_node {name}")
    opened = sim._on_gripper(GripperCommand.Request(command=0, width=0.0),
                             GripperCommand.Response())
    assert opened.success
    response = sim._on_reset(ResetEpisode.Request(seed=3), ResetEpisode.Response())
    assert response.success and len(response.tasks) == sim.config.num_blocks


# ============================================================================= motion_server
@pytest.fixture(scope="module")
def motion():
    from hrc_motion.ros.motion_server import MotionServer

    node = MotionServer()
    node._on_tasks(TaskObjectArray(header=Header(frame_id="world"),
                                   objects=[task_object(k, 0.45, -0.2 + 0.1 * k)
                                            for k in range(4)]))
    state = JointState(name=list(ARM_JOINT_NAMES), position=[float(v) for v in Q_HOME])
    state.header.stamp.sec = 10
    node.robot._on_joint_state(state)
    try:
        yield node
    finally:
        node.destroy_node()


def motion_state(node) -> tuple:
    robot = node.robot
    return (id(node._blocks), sorted(node._blocks), robot.now(),
            tuple(robot.joint_positions()), id(robot.human_arms()),
            tuple(robot._safety_ticks))


@FUZZ
@given(goal=bad_goal(known_ids=(0, 1, 2, 3)))
def test_motion_refuses_bad_goals(motion, goal):
    TALLY.add("motion_server /motion/execute_task (goal)", goal)
    before = motion_state(motion)
    error, _ = motion._goal_error(goal)
    assert error, f"goal accepted: {goal}"
    assert motion_state(motion) == before


class _GoalHandle:
    """What an rclpy ServerGoalHandle gives an execute callback: the request, the end calls."""

    def __init__(self, request) -> None:
        self.request, self.ended = request, []

    def abort(self) -> None:
        self.ended.append("aborted")

    def succeed(self) -> None:
        self.ended.append("succeeded")

    def canceled(self) -> None:
        self.ended.append("canceled")

    def publish_feedback(self, _feedback) -> None:
        self.ended.append("feedback")


@FUZZ
@given(goal=bad_stand_by())
def test_motion_aborts_bad_stand_bys(motion, goal):
    TALLY.add("motion_server /motion/stand_by (goal)", goal)
    before = motion_state(motion)
    handle = _GoalHandle(goal)
    result = motion._run_stand_by(handle)
    assert handle.ended == ["aborted"] and not result.success and not result.fault
    assert "stand-by duration" in result.message and result.ticks == 0
    assert motion_state(motion) == before


@FUZZ
@given(msg=bad_task_list())
def test_motion_drops_bad_task_lists(motion, msg):
    TALLY.add("motion_server /perception/tasks", msg)
    before = motion_state(motion)
    motion._on_tasks(msg)
    assert motion_state(motion) == before and 999 not in motion._blocks


@FUZZ
@given(msg=bad_joint_state())
def test_motion_drops_bad_joint_states(motion, msg):
    TALLY.add("motion_server /joint_states", msg)
    before = motion_state(motion)
    motion.robot._on_joint_state(msg)
    assert motion_state(motion) == before


@FUZZ
@given(msg=bad_human_arms())
def test_motion_drops_bad_human_arms(motion, msg):
    TALLY.add("motion_server /perception/human_arms", msg)
    before = motion_state(motion)
    motion.robot._on_human_arms(msg)
    assert motion_state(motion) == before


@FUZZ
@given(frame=st.text(min_size=1, max_size=20).filter(lambda f: f != "world"))
def test_motion_drops_human_arms_and_tasks_in_another_frame(motion, frame):
    from fuzz_inputs import arms_msg, capsule

    TALLY.add("motion_server frame_id", frame)
    before = motion_state(motion)
    motion.robot._on_human_arms(arms_msg([capsule(0, 0)], frame_id=frame))
    motion._on_tasks(TaskObjectArray(header=Header(frame_id=frame), objects=[task_object(999)]))
    assert motion_state(motion) == before


@FUZZ
@given(msg=bad_sim_safety())
def test_motion_drops_bad_sim_safety(motion, msg):
    TALLY.add("motion_server /sim/safety", msg)
    before = motion_state(motion)
    motion.robot._on_sim_safety(msg)
    assert motion_state(motion) == before


@FUZZ
@given(values=st.lists(any_float, min_size=0, max_size=12), sec=st.integers(0, 2**31 - 1))
def test_motion_arbitrary_joint_states_never_raise(motion, values, sec):
    names = list(ARM_JOINT_NAMES[:len(values)])
    msg = JointState(name=names, position=values[:len(names)])
    msg.header.stamp.sec = sec
    TALLY.add("motion_server /joint_states (arbitrary)", msg)
    motion.robot._on_joint_state(msg)
    q = motion.robot.joint_positions()
    assert q.shape == (7,) and np.all(np.isfinite(q))


def test_motion_counts_and_still_serves(motion):
    for name in ("/motion/execute_task (goal)", "/motion/stand_by (goal)", "/perception/tasks",
                 "/joint_states", "/perception/human_arms", "/sim/safety"):
        tried(f"motion_server {name}")
    tried("motion_server frame_id", 50)
    goal_error, yaw = motion._goal_error(bad_goal_valid())
    assert goal_error == "" and yaw == 0.0


def bad_goal_valid():
    from hrc_interfaces.action import ExecuteTask

    return ExecuteTask.Goal(task_id=1, target=Point(x=0.45, y=-0.1, z=0.05))


# =============================================================================== task_planner
@pytest.fixture(scope="module")
def planner_env():
    from hrc_task_rl.ros.ros_env import HrcRosEnv

    node = rclpy.create_node("task_planner")
    env = HrcRosEnv(node, timeout=1.0)
    try:
        yield env
    finally:
        node.destroy_node()


def planner_state(env) -> tuple:
    return (env.world._tasks.count, id(env.world._tasks.value), env.world._arms.count)


@FUZZ
@given(msg=bad_task_list())
def test_planner_drops_bad_task_lists(planner_env, msg):
    TALLY.add("task_planner /sim/tasks", msg)
    before = planner_state(planner_env)
    planner_env.world._on_tasks(msg)
    assert planner_state(planner_env) == before


@FUZZ
@given(msg=bad_human_arms())
def test_planner_drops_bad_human_arms(planner_env, msg):
    TALLY.add("task_planner /sim/human_arms", msg)
    before = planner_state(planner_env)
    planner_env.world._on_arms(msg)
    assert planner_state(planner_env) == before


def arm_state(stamp) -> JointState:
    return JointState(header=Header(stamp=stamp), name=list(ARM_JOINT_NAMES),
                      position=[float(v) for v in Q_HOME])


@FUZZ
@given(msg=bad_joint_state())
def test_planner_drops_bad_joint_states(planner_env, msg):
    """Not the arm's state: it must not move the env's sim clock (nor fake a sim restart)."""
    TALLY.add("task_planner /joint_states", msg)
    executor = planner_env.executor
    executor._on_joint_state(arm_state(msg.header.stamp))  # the valid state of that instant
    msg.header.stamp.sec = 0  # and a bad one from "the past"
    before = (executor._state.count, executor._state.value, executor.sim_restarts)
    executor._on_joint_state(msg)
    assert (executor._state.count, executor._state.value, executor.sim_restarts) == before


@FUZZ
@given(stamp=any_stamp)
def test_planner_joint_state_clock_never_raises(planner_env, stamp):
    TALLY.add("task_planner /joint_states (stamps)", stamp)
    planner_env.executor._on_joint_state(arm_state(stamp))
    seconds, _ = planner_env.executor._state.value
    assert math.isfinite(seconds)


def test_planner_counts(planner_env):
    for name in ("/sim/tasks", "/sim/human_arms", "/joint_states", "/joint_states (stamps)"):
        tried(f"task_planner {name}")


# ============================================================================= perception_node
@pytest.fixture(scope="module")
def perception():
    from hrc_perception.ros.perception_node import PerceptionNode

    node = PerceptionNode()
    try:
        yield node
    finally:
        node.destroy_node()


def valid_info() -> CameraInfo:
    return CameraInfo(width=64, height=48, distortion_model="plumb_bob",
                      k=[50.0, 0.0, 32.0, 0.0, 50.0, 24.0, 0.0, 0.0, 1.0], d=[0.0] * 5)


def perception_state(node) -> tuple:
    last = {side: (t, tuple((tuple(c.start), c.radius) for c in caps))
            for side, (t, caps) in node.arms._last.items()}
    return (id(node._last_tasks_msg), repr(node._last_tasks_msg), last,
            node.robot_from_camera.tobytes())


def now_sec(node) -> int:
    return int(node.get_clock().now().nanoseconds // 10**9)


@FUZZ
@given(msg=bad_image())
def test_perception_drops_bad_images(perception, msg):
    TALLY.add("perception_node /camera/image_raw", msg)
    perception._on_camera_info(valid_info())
    before = perception_state(perception)
    perception._on_image(msg)
    assert perception_state(perception) == before


@FUZZ
@given(msg=bad_camera_info())
def test_perception_refuses_bad_camera_info(perception, msg):
    TALLY.add("perception_node /camera/camera_info", msg)
    before = perception_state(perception)
    perception._on_camera_info(msg)
    assert perception._camera is None  # images are ignored until a valid CameraInfo
    assert perception_state(perception) == before


@FUZZ
@given(data=st.data())
def test_perception_drops_bad_skeletons(perception, data):
    now = perception.get_clock().now().nanoseconds  # fresh: dropped for its defect alone
    msg = data.draw(bad_skeleton(sec=now // 10**9, nanosec=now % 10**9))
    TALLY.add("perception_node /human/skeleton", msg)
    before = perception_state(perception)
    perception._on_skeleton(msg)
    assert perception_state(perception) == before


@FUZZ
@given(sec=st.integers(-2**31, 2**31 - 1), frame=st.sampled_from(("world", "", "camera")))
def test_perception_drops_stale_future_or_foreign_skeletons(perception, sec, frame):
    now = now_sec(perception)
    if abs(sec - now) <= 1 and frame in ("world", ""):
        return
    n = len(BODY_18_NAMES)
    keypoints = [[0.6, 0.0, 0.3]] * n
    keypoints[3], keypoints[4] = [0.5, 0.2, 0.3], [0.7, 0.2, 0.3]
    keypoints[6], keypoints[7] = [0.5, -0.2, 0.3], [0.7, -0.2, 0.3]
    msg = skeleton(keypoints, [1.0] * n, sec=sec, frame_id=frame)
    TALLY.add("perception_node /human/skeleton (stamp, frame)", msg)
    perception.skeleton_frame = "world"
    try:
        before = perception_state(perception)
        perception._on_skeleton(msg)
        assert perception_state(perception) == before
    finally:
        perception.skeleton_frame = ""


@FUZZ
@given(values=st.lists(any_float, min_size=7, max_size=7),
       frame=st.sampled_from(("world", "camera", "")))
def test_perception_refuses_bad_camera_poses(perception, values, frame):
    q = np.array(values[3:])
    with np.errstate(all="ignore"):
        plausible = (np.all(np.isfinite(values)) and abs(np.linalg.norm(q) - 1.0) < 1e-3)
    if plausible and frame == "world":
        return
    msg = PoseStamped(header=Header(frame_id=frame), pose=Pose(
        position=Point(x=values[0], y=values[1], z=values[2]),
        orientation=Quaternion(x=values[3], y=values[4], z=values[5], w=values[6])))
    TALLY.add("perception_node camera pose", msg)
    before = perception_state(perception)
    perception._on_camera_pose(msg)
    assert perception_state(perception) == before


def test_perception_counts_and_still_serves(perception):
    for name in ("/camera/image_raw", "/camera/camera_info", "/human/skeleton",
                 "/human/skeleton (stamp, frame)", "camera pose"):
        tried(f"perception_node {name}")
    perception._on_camera_info(valid_info())
    assert perception._camera is not None
    n = len(BODY_18_NAMES)
    keypoints = [[0.6, 0.0, 0.3]] * n
    keypoints[3], keypoints[4] = [0.5, 0.2, 0.3], [0.7, 0.2, 0.3]
    keypoints[6], keypoints[7] = [0.5, -0.2, 0.3], [0.7, -0.2, 0.3]
    now = perception.get_clock().now().nanoseconds
    perception._on_skeleton(skeleton(keypoints, [1.0] * n, sec=now // 10**9,
                                     nanosec=now % 10**9))
    assert set(perception.arms._last) == {0, 1}
