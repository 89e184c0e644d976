# Safety truth of the simulator (PyBullet contact points, not a collision model), published by
# sim_node on /sim/safety once per control tick. A real robot has no such topic.
# header.stamp is the sim time of the tick (the stamp of the /joint_states of the same tick);
# header.frame_id is the world frame.
std_msgs/Header header

# Robot-human-arm contacts during the last tick: distinct (robot link or held block, arm
# primitive) pairs at distance <= 0 at any physics step of the tick.
uint32 tick_contacts
# Contact events of the episode so far: ticks in contact whose previous tick was contact-free.
uint32 episode_contacts
# Ticks of the episode so far with at least one contact.
uint32 episode_contact_ticks

# Robot-to-human-arm separation at the end of the last tick (metres); inf when nothing is
# within 1.5 m.
float64 tick_min_distance
# Smallest tick_min_distance of the episode so far (metres); inf before the first tick.
float64 episode_min_distance
