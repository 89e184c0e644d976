# The blocks currently known, in the header frame.
std_msgs/Header header
TaskObject[] objects
