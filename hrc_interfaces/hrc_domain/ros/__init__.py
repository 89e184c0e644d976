"""The ROS shell pieces every node package shares: message conversions of the domain types and
lean entity options for per-tick topics. Imports rclpy and the message packages; the rest of
hrc_domain does not."""
