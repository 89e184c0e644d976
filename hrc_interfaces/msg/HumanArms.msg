# The human's arms as collision primitives. header.stamp is the time the arms were observed
# (a consumer compares it to its clock to decide whether the data is stale).
uint8 SOURCE_GROUND_TRUTH=0
uint8 SOURCE_PERCEPTION=1

std_msgs/Header header
uint8 source
ArmCapsule[] capsules
