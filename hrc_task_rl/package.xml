<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hrc_task_rl</name>
  <version>0.1.0</version>
  <description>PPO task planner, baselines and the Gym adapters over ROS and in-process.</description>
  <maintainer email="hrc@example.org">hrc developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>hrc_interfaces</exec_depend>
  <!-- the in-process twin (core/inproc.py, train) runs the simulator; the graph nodes do not -->
  <exec_depend>hrc_sim</exec_depend>
  <exec_depend>hrc_motion</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- pip-only (requirements.txt): gymnasium, stable-baselines3, torch (CPU), tqdm, rich -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
