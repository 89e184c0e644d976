"""The domain contract every hrc package shares, with neither rclpy nor pybullet (except the
ROS shells' :mod:`hrc_domain.ros`, imported only by node code).

- :mod:`hrc_domain.panda`: the Franka Panda's joint names, official limits and home pose.
- :mod:`hrc_domain.types`: value types passed between layers (Capsule, HumanArmsState, Block, ...).
- :mod:`hrc_domain.scene`: the cell's geometry (SceneConfig), loaded from a YAML cell file.
- :mod:`hrc_domain.skeleton`: the ZED BODY_18 keypoint layout and the hand convention.
- :mod:`hrc_domain.ros`: message conversions shared by the node packages (``stamp_seconds``,
  ``human_arms_from_msg``), readers of the per-tick HumanArms and SimSafety bytes
  (:mod:`hrc_domain.ros.cdr`), lean per-tick publishers/subscriptions and polled topics.
- :mod:`hrc_domain.startup`: a node's start-up: exit code 2 naming the key of a bad configuration.
"""
