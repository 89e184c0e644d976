"""ROS adapters of hrc_sim: the sim node and its message conversions."""
