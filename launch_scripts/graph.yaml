# The hrc node graph. Each entry is one process, started exactly like
#   ros2 run <package> <executable> --ros-args -r __node:=<name> --params-file <share/package/config/...>
# (see launch_scripts/hrc_bringup.py). `profiles` says in which bring-up profile a node runs:
# `sim` is the simulation, `real` expects a robot driver, a camera and a skeleton source instead of
# sim_node. Keep this file simple: it maps one-to-one onto a ROS 2 launch file's Node actions.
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
    profiles: [sim, real]
  - name: motion_server
    package: hrc_motion
    executable: motion_server
    config: [motion.yaml]
    profiles: [sim, real]
  - name: task_planner
    package: hrc_task_rl
    executable: task_planner
    config: [task_planner.yaml]
    profiles: [sim, real]
