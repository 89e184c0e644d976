# sim_node parameters (defaults; mirrored in hrc_sim/ros/sim_node.py PARAMETERS).
sim_node:
  ros__parameters:
    clock_mode: realtime          # realtime | sync (see the README: sync acknowledgement)
    real_time_factor: 1.0         # realtime only: sim seconds per wall second
    control_period: 0.0333333333  # s; a multiple of the 1/240 s physics step
    frame_id: world               # robot base frame of every pose/point
    camera_frame_id: camera_optical
    gui: false
    physics: dynamic              # dynamic | kinematic (trajectory followed exactly)
    seed: 0                       # first episode at start-up
    num_blocks: 12
    cell_file: ""                 # cell YAML (hrc_interfaces/cells); "" = the paper's table
    human:
      model: gaussian             # gaussian | uniform | static
      sigma: 0.08                 # m
      resample_period: 2.0        # s
      speed: 0.3                  # m/s, bound on hand speed
      static_positions: [0.9, -0.2, 0.9, 0.2]   # left x, y, right x, y (static model)
    camera_rate: 1.0              # Hz of sim time; 0 = no images
    camera_worker: true           # realtime: render in a child process (ticks never stall)
    markers_rate: 5.0             # Hz of sim time; 0 = no markers
    sync:
      republish_period: 0.5       # wall s between re-publications while awaiting an ack
      timeout: 0.0                # wall s before advancing without an ack; 0 = never
