# One step of the task planner (Algorithm 2): what evaluation bags record.
std_msgs/Header header
uint32 episode
uint32 step
int64 seed
string strategy
string human_model
# Action position on the table plane (metres, robot base frame).
float64 action_x
float64 action_y
# The task assigned to the action (nearest remaining block); -1 when none was assigned.
int32 task_id
bool goal_collision
bool achieved
uint32 replans
float64 reward
# Smallest robot-to-human-arm distance during the step (metres).
float64 min_distance
# Robot-human contacts during the step (simulation truth; 0 on a real robot).
uint32 contacts
