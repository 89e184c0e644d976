# The paper's cell (section IV-A, Fig. 4): a Panda on a 1.3 x 1.4 m table, the human across it at +x,
# the bin beside the robot at -y. Frame: the robot base, z = 0 on the table top. Metres.
workspace_low: [0.30, -0.35]      # (x, y) corner of the region where blocks lie and hands move
workspace_high: [0.70, 0.35]      # the 10x10 observation grid covers exactly this rectangle
table_center: [0.45, 0.0, -0.02]  # the table box's centre (its top face is at z = 0)
table_size: [1.3, 1.4, 0.04]
bin_center: [0.0, -0.55]          # (x, y) of the bin floor's centre
bin_size: [0.30, 0.25, 0.12]      # (x, y, wall height)
block_size: 0.05                  # edge of the cube blocks
arm_height: 0.10                  # z of the human forearm axis and hand centre
forearm_length: 0.28              # the cylinder-sphere arm model
forearm_radius: 0.045
hand_radius: 0.06
human_side_x: 1.05                # x of the table edge the arms enter from
