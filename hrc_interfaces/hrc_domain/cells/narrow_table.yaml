# An example of another cell: a narrower, deeper table (0.9 x 1.0 m) with the bin on the robot's
# left (+y) and a workspace of 0.36 x 0.5 m. Frame and units as in panda_table.yaml.
workspace_low: [0.32, -0.22]
workspace_high: [0.68, 0.28]
table_center: [0.40, 0.05, -0.02]
table_size: [0.9, 1.0, 0.04]
bin_center: [0.05, 0.50]
bin_size: [0.26, 0.22, 0.12]
block_size: 0.05
arm_height: 0.10
forearm_length: 0.28
forearm_radius: 0.045
hand_radius: 0.06
human_side_x: 0.85
