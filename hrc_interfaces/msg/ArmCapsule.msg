# One primitive of a human-arm obstacle: a cylinder (forearm) or a sphere (hand).
# Coordinates are in the frame of the enclosing message's header (robot base frame, metres).
uint8 SIDE_LEFT=0
uint8 SIDE_RIGHT=1
uint8 KIND_CYLINDER=0
uint8 KIND_SPHERE=1

uint8 side
uint8 kind
# Cylinder: axis from start (elbow end) to end (wrist end). Sphere: centre at start, end == start.
geometry_msgs/Point start
geometry_msgs/Point end
# Radius in metres, without any safety inflation (consumers add their own).
float64 radius
