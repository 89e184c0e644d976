# Parameters of the task_planner node (defaults identical to the node's declarations).
task_planner:
  ros__parameters:
    strategy: ppo            # ppo | random | logical | sequential
    model_path: ""           # "" = the shipped policy (hrc_task_rl/policies/ppo_hrc.zip)
    episodes: 0              # 0 = back to back until stopped; N = exit after N episodes
    seed: 0                  # episode k uses seed + k
    source: sim              # sim (/sim/tasks, /sim/human_arms) | perception (/perception/...)
    num_blocks: 12
    num_to_pick: 6           # paper: 6 of 12
    max_steps: 20            # truncation
    human_model: gaussian    # gaussian | uniform | static
    sigma: 0.0               # metres; 0 = the sim's default
    resample_period: 0.0     # seconds; 0 = the sim's default
    occupied_hold: 1.0       # sim seconds the robot holds after an occupied goal
    arm_marking: footprint   # footprint | hand (observation grid)
    goal_check: motion       # motion (hrc_motion model on the grasp goals) | column
    inflation: 0.02          # metres on the arms for the goal check (= motion_server's)
    startup_timeout: 60.0    # seconds to wait for sim_node and motion_server
    timeout: 30.0            # seconds per service call / goal acceptance / first message
    task_timeout: 300.0      # seconds one pick-and-drop may take
    cell_file: ""            # cell YAML (hrc_interfaces/cells); "" = the paper's table
