# perception_node parameters (defaults mirrored in ros/perception_node.py PARAMETERS).
# Transforms are [x, y, z, qx, qy, qz, qw] (metres, unit quaternion) or 16 values (row-major 4x4).
# camera.extrinsic and tasks.region_low / region_high follow the cell unless set here (see
# cell_parameters in ros/perception_node.py): the overhead camera 1 m above the workspace centre,
# image top towards +x, and the workspace grown by 5 cm.
perception_node:
  ros__parameters:
    cell_file: ""                   # cell YAML (hrc_interfaces/cells); "" = the paper's table
    frame_id: world                 # robot base frame of the published tasks and arms
    warn_period: 2.0                # s, throttle of each kind of warning
    camera:
      # extrinsic: [x, y, z, qx, qy, qz, qw]   T_robot_camera of the optical frame (x right,
      #                                         y down, z forward); default: the cell's
      max_info_age: 5.0             # s; images are dropped when CameraInfo stopped arriving
      pose_topic: ""                # PoseStamped overriding extrinsic (the sim: /camera/pose)
    markers:
      dictionary: DICT_4X4_50
      marker_length: 0.0375         # m, black square side (the sim: 6/8 of the 5 cm top face)
      block_size: 0.05              # m, cube edge
      corner_refinement: subpix     # none | subpix | contour | apriltag
      snap_to_table: true           # corners' rays onto the block-top plane (mm accuracy)
      max_tilt_deg: 25.0            # PnP tilt limit, used only without snap_to_table
      max_height_error: 0.06        # m above (snapped) / off (PnP) the block-top plane: not on table
      max_shape_error: 0.12         # snapped corners' RMS distance from a square, of its side
      max_shrink: 0.12              # snapped square may be this much smaller (blur thins borders)
      min_contrast: 0.2             # quiet zone vs black border, Michelson; below: not a marker
      min_bit_margin: 1.0           # soft bits must fit the id this much better than any other
      prefilter_sigma: 0.8          # px Gaussian before detection (sensor noise); 0 = off
      prefilter_noise_target: 2.5   # grey levels of noise left: on noisy frames the pre-filter
      prefilter_sigma_max: 1.5      #   grows up to this (px); target 0 = always prefilter_sigma
      threshold_window_min: 3       # px, smallest adaptive-threshold window (every 10 px up to
      threshold_window_max: 23      #   the largest); 13 is faster under noise (docs/perception.md)
      sharpen_sigma: 4.0            # px Gaussian of the unsharp mask re-reading unread squares
      sharpen_amount: 3.0           # its gain (heavy blur); 0 = no second reading
      bit_pixels_per_cell: 8        # rectified pixels per marker cell when reading bits
      bit_cell_margin: 0.3          # fraction of a cell ignored at its border (blur)
      error_correction_rate: 1.0    # 0..1 of the dictionary's correctable bits
    table:
      pose: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]   # T_robot_table, z = 0 the table top
    tasks:
      # region_low: [x, y], region_high: [x, y]   m, robot-frame xy where blocks count as
      #                                           tasks; default: the cell's workspace + 5 cm
      gone_after: 1.0               # s of unexplained misses before a block is gone (picked)
      gone_after_frames: 3
      hidden_max_age: 0.0           # s a block hidden under an arm is kept; 0 = forever
      occlusion_margin: 0.01        # m added to arm radii when explaining a miss
      republish_period: 1.0         # wall s: re-send the latest list (its own stamp) if no frame
    skeleton:
      extrinsic: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]   # T_robot_skeleton (ZED camera frame)
      frame_id: ""                  # expected Skeleton header frame ("" accepts any)
    arms:
      forearm_radius: 0.045         # m
      hand_radius: 0.06             # m
      hand_offset: 0.08             # m, wrist -> hand-sphere centre along the forearm
      inflation: 0.0                # m added to both radii (keypoint error, not safety margin)
      min_confidence: 0.5           # 0..1
      forearm_length_min: 0.05      # m
      forearm_length_max: 0.60      # m
      stale_after: 0.5              # s
    debug_image:
      enabled: false
