# Parameters of the motion_server node (defaults mirror hrc_motion/ros/motion_server.py).
motion_server:
  ros__parameters:
    strategy: re-rrt          # re-rrt (Algorithm 1) | fixed-k (replan every replan_period ticks)
    lookahead: 10             # m: waypoints checked ahead every control tick
    replan_period: 5          # k: ticks between replans of the fixed-k strategy
    planner: RRTstar          # OMPL planner name (see hrc_motion/core/planner.py)
    planning_time: 0.5        # s, planning budget per request
    planning_iterations: 0    # > 0: iteration budget instead of time (deterministic runs)
    inflation: 0.02           # m, safety margin added to the human-arm primitives
    max_obstacle_age: 0.5     # s, older human-arm data means hold
    control_rate: 30.0        # Hz, must equal the sim's (or driver's) control rate
    latency_charge: measured  # measured (planner wall time) | fixed (fixed_latency per request)
    fixed_latency: 0.1        # s charged per planning request when latency_charge is fixed
    max_duration: 20.0        # s of robot time per move before it fails
    max_stand_by: 60.0        # s of robot time: the longest StandBy goal accepted
    speed_scale: 0.5          # fraction of the Panda's joint velocity limits
    retreat: true             # evade a near arm instead of holding (beyond the paper)
    retreat_margin: 0.06      # m of clearance below which a holding robot retreats
    retreat_horizon: 0.3      # s ahead the arms are swept (observed velocity) for the retreat
    rejoin_patience: 0        # ticks a retreated robot waits for its plan to clear; 0 = replan
    predict_arms: true        # also check the arms one control tick ahead (extrapolated)
    max_human_speed: 1.0      # m/s cap of that extrapolation
    seed: 1                   # planner random seed (>= 1)
    frame_id: world           # frame of the path markers
    state_timeout: 5.0        # wall s without a new /joint_states before a task fails
    arms_wait: 0.25           # wall s a tick waits for human arms as new as the joint state
    task_wait: 2.0            # wall s a goal waits for its task id on /perception/tasks
    marker_every: 5           # publish the path marker every this many control ticks
    safety_topic: /sim/safety # SimSafety truth for result contacts / min distance; "" = off
    cell_file: ""             # cell YAML (hrc_interfaces/cells); "" = the paper's table
