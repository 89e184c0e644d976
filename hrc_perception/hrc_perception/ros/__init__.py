"""ROS 2 adapters of hrc_perception: the perception node and its message conversions."""
