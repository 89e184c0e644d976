# Body keypoints as a ZED SDK body tracker gives them, in the header frame (metres).
# layout names the keypoint order, e.g. "ZED_BODY_18"; keypoints[i] and confidences[i] belong to
# keypoint index i of that layout. Keypoints that were not detected have confidence 0.
std_msgs/Header header
string layout
geometry_msgs/Point[] keypoints
# Detection confidence in [0, 1] (the ZED SDK reports 0..100; an adapter divides by 100).
float32[] confidences
