"""CPU per call of the Python work of one control tick through ROS, each next to what it
replaced: building the sim's messages, the task list check, reading the robot's messages.

    python bench/ros_tick_costs.py [--calls 2000]

No DDS here: publishing and the transport are in bench/env_step.py --profile-nodes. The World
is a real one (12 blocks, 90 ticks after a reset, the blocks at rest); figures are microseconds
of process time per call.
"""

from __future__ import annotations

import argparse
import time


def per_call(function, calls: int) -> float:
    for _ in range(max(20, calls // 20)):
        function()
    start = time.process_time()
    for _ in range(calls):
        function()
    return (time.process_time() - start) / calls * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--calls", type=int, default=2000)
    args = parser.parse_args()

    from hrc_domain.panda import Q_MAX, Q_MIN
    from hrc_domain.ros import cdr
    from hrc_domain.ros.conversions import human_arms_from_msg, read_human_arms
    from hrc_domain.types import Capsule
    from hrc_motion.ros import conversions as motion_cv
    from hrc_sim.core.world import World
    from hrc_sim.ros import conversions as sim_cv
    from rclpy.serialization import deserialize_message, serialize_message

    from hrc_interfaces.msg import ArmCapsule, HumanArms, SimSafety, TaskObjectArray

    world = World()
    world.reset(0)
    for _ in range(90):
        world.step_control_period()
    arms, blocks = world.human_arms(), world.all_blocks()
    arms_buffer, tasks_buffer = sim_cv.HumanArmsBuffer("world"), sim_cv.TasksBuffer("world")
    safety_buffer = sim_cv.SimSafetyBuffer("world")
    arms_msg = arms_buffer.fill(arms, 10**9)
    arms_bytes = serialize_message(arms_msg)
    safety_bytes = serialize_message(sim_cv.sim_safety_msg(0, 0.5, world.safety, 10**9, "world"))
    joint_state = sim_cv.JointStateBuffer().fill(10**9, world.joint_positions(),
                                                 world.joint_velocities(),
                                                 world.finger_positions(),
                                                 world.finger_velocities())
    reader = motion_cv.JointStateReader()
    trajectory = motion_cv.TrajectoryBuffer(1 / 30).fill((Q_MIN + Q_MAX) / 2)
    n = args.calls

    def arms_built_anew():
        return HumanArms(header=sim_cv.header(10**9, "world"), source=0, capsules=[
            ArmCapsule(side=int(c.side), kind=int(c.kind), start=sim_cv._point(c.start),
                       end=sim_cv._point(c.end), radius=float(c.radius))
            for c in arms.capsules])

    def tasks_built_anew():
        return TaskObjectArray(header=sim_cv.header(10**9, "world"),
                               objects=[sim_cv.task_object(b) for b in blocks])

    def capsules_one_by_one():
        return tuple(Capsule(c.side, c.kind, c.start, c.end, c.radius) for c in arms.capsules)

    rows = [
        ("sim: HumanArms built anew", per_call(arms_built_anew, n)),
        ("sim: HumanArms refilled (HumanArmsBuffer)", per_call(
            lambda: arms_buffer.fill(arms, 10**9), n)),
        ("sim: SimSafety built anew", per_call(lambda: SimSafety(
            header=sim_cv.header(10**9, "world"), tick_contacts=0,
            episode_contacts=int(world.safety.contact_events),
            episode_contact_ticks=int(world.safety.contact_ticks), tick_min_distance=0.5,
            episode_min_distance=float(world.safety.min_distance)), n)),
        ("sim: SimSafety refilled (SimSafetyBuffer)", per_call(
            lambda: safety_buffer.fill(0, 0.5, world.safety, 10**9), n)),
        ("sim: task list check, Blocks + task_list_key", per_call(
            lambda: sim_cv.task_list_key(world.all_blocks()), n)),
        ("sim: task list check, block_poses_key", per_call(
            lambda: sim_cv.block_poses_key(world.block_poses()), n)),
        ("sim: 12-block TaskObjectArray built anew", per_call(tasks_built_anew, n // 4)),
        ("sim: 12-block TaskObjectArray refilled (TasksBuffer)", per_call(
            lambda: tasks_buffer.fill(blocks, 10**9), n // 4)),
        ("sim: JointTrajectory parsed and checked", per_call(
            lambda: sim_cv.trajectory_from_msg(trajectory), n)),
        ("sim: JointTrajectory parsed (the World checks)", per_call(
            lambda: sim_cv.trajectory_from_msg(trajectory, validate=False), n)),
        ("robot: HumanArms bytes, rclpy deserialisation", per_call(
            lambda: deserialize_message(arms_bytes, HumanArms), n)),
        ("robot: HumanArms bytes, hrc_domain.ros.cdr", per_call(
            lambda: cdr.human_arms_fields(arms_bytes), n)),
        ("robot: SimSafety bytes, rclpy deserialisation", per_call(
            lambda: deserialize_message(safety_bytes, SimSafety), n)),
        ("robot: SimSafety bytes, hrc_domain.ros.cdr", per_call(
            lambda: cdr.sim_safety_fields(safety_bytes), n)),
        ("robot: 4 Capsules, one by one", per_call(capsules_one_by_one, n)),
        ("robot: HumanArms message -> HumanArmsState", per_call(
            lambda: human_arms_from_msg(arms_msg), n)),
        ("robot: HumanArms bytes -> HumanArmsState (read_human_arms)", per_call(
            lambda: read_human_arms(arms_bytes), n)),
        ("robot: JointState -> q, names looked up", per_call(
            lambda: motion_cv.arm_positions_from_joint_state(joint_state), n)),
        ("robot: JointState -> q, JointStateReader", per_call(
            lambda: reader.arm_positions(joint_state), n)),
    ]
    world.close()
    width = max(len(name) for name, _ in rows)
    print(f"{'call':<{width}}  us/call")
    for name, value in rows:
        print(f"{name:<{width}}  {value:7.1f}")


if __name__ == "__main__":
    main()
