# One pickable block. id is the block id (equal to its ArUco marker id).
uint8 STATE_ON_TABLE=0
uint8 STATE_HELD=1
uint8 STATE_IN_BIN=2

int32 id
geometry_msgs/Pose pose
uint8 state
