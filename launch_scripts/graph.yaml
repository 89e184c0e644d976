# The hrc node graph. Each entry is one process, started exactly like
#   ros2 run <package> <executable> --ros-args -r __node:=<name> [-r __ns:=<namespace>]
#       --params-file <share/package/config/...> [-p key:=value ...] [-r from:=to ...]
# (see launch_scripts/hrc_bringup.py). Keys of an entry:
#   name, package, executable   required
#   config      parameter files of the package's share/<pkg>/config/ (keys under the node name)
#   params      parameter overrides (-p)
#   remaps      topic/service remaps {from: to} (-r)
#   namespace   node namespace (-r __ns:=...); absolute topic names are not affected
#   profiles    bring-up profiles the entry runs in (default: all)
#   restart     true: restart the node when it exits, at most max_restarts times (default 3);
#               otherwise a node that exits stops the whole graph
# Keep this file simple: it maps one-to-one onto a ROS 2 launch file's Node actions.
#
# Profiles:
#   sim   the simulation: sim_node publishes everything a robot, a camera and a ZED would.
#   real  everything but sim_node. The robot side must provide (standard names; remap here if
#         your driver uses others):
#           /joint_states                      sensor_msgs/JointState, panda_joint1..7 + fingers
#           /arm_controller/joint_trajectory   trajectory_msgs/JointTrajectory (subscribed,
#                                              JointTrajectoryController semantics)
#           /gripper/command                   hrc_interfaces/srv/GripperCommand (served)
#           /camera/image_raw, /camera/camera_info   the overhead camera (perception_node input)
#           /human/skeleton                    hrc_interfaces/msg/Skeleton, ZED BODY_18 layout
#         and, for the task planner's episodes, /sim/reset_episode (ResetEpisode): on a real
#         cell an operator tool that lays the blocks out and answers when done.
nodes:
  - name: sim_node
    package: hrc_sim
    executable: sim_node
    config: [sim.yaml]
    profiles: [sim]
  - name: perception_node
    package: hrc_perception
    executable: perception_node
    config: [perception.yaml]
    params: {use_sim_time: true}                # the sim stamps camera and skeleton on /clock
    profiles: [sim]
  - name: perception_node
    package: hrc_perception
    executable: perception_node
    config: [perception.yaml]
    profiles: [real]
  - name: motion_server
    package: hrc_motion
    executable: motion_server
    config: [motion.yaml]
    profiles: [sim, real]
    restart: true
    max_restarts: 3
  - name: task_planner
    package: hrc_task_rl
    executable: task_planner
    config: [task_planner.yaml]
    profiles: [sim]
  - name: task_planner
    package: hrc_task_rl
    executable: task_planner
    config: [task_planner.yaml]
    params: {source: perception}                # no ground truth on a real cell
    profiles: [real]
