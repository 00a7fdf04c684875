# Values shared by every scenario. A scenario file (rural.yaml, highway.yaml) is merged over this
# one (implicitly, or by naming another base with `extends: NAME`); overrides come last.
scenario: base
vehicle: compact_ev               # configs/vehicles/<name>.yaml or a path
vehicle_overrides: {}             # e.g. {road_friction: 0.5}
vehicle_model: dstp               # dstp | full
traffic_vehicles: null            # N per episode; null: from the traffic densities

simulation:
  physics_frequency: 100          # [Hz] vehicle model (DSTP at 100 Hz)
  traffic_frequency: 20           # [Hz] IDM / MOBIL step
  policy_frequency: 10            # [Hz] agent decisions

episode:
  duration: 60.0                  # [s] truncation
  initial_speed: [18.0, 24.0]     # [m/s] ego start speed, uniform
  max_sideslip: 0.35              # [rad] |β| above it: lost control (20°)
  max_heading_error: 1.57         # [rad] |ψ − ψ_road| above it: spun
  start_in_passing_lane: 0.0      # probability of starting in the passing lane, mid-pass (curriculum)
  start_pass_progress: [0.0, 0.0] # how far that pass is under way at the start, uniform [lo, hi] (0..0.95)
  start_lateral: [1.0, 1.0]       # how far across that start is, uniform [lo, hi]: 0 home lane centre, 1 passing lane centre

action:
  type: continuous                # continuous: Box(-1, 1, (2,)) [steer, pedal]; discrete: 5 meta-actions
  steer_scale: 0.06               # [rad] road-wheel command at action[0] = ±1 (≈ 12 m/s² at 25 m/s)
  target_speeds: [15.0, 20.0, 25.0, 30.0]  # [m/s] FASTER / SLOWER (discrete)
  lateral_time_constant: 0.8      # [s] lane controller v_lat = Δd / τ_lat (discrete, manoeuvre, baseline)
  max_lateral_speed: 2.0          # [m/s]
  heading_time_constant: 0.3      # [s]
  max_lateral_accel: 4.0          # [m/s²] steering cap of the lane controller
  speed_gain: 0.5                 # [1/(m/s)] pedal per m/s of speed error
  max_brake_pedal: 0.4            # speed controller brakes at most -0.4 (≈ 5 m/s²; more spins the car in a lane change)
  # type: manoeuvre (FOLLOW / PASS decisions, envs/controllers.py manoeuvre_kernel) also reads:
  pass_overspeed: 5.0             # [m/s] PASS drives at v_lim + this
  follow_time_headway: 0.8        # [s] IDM T while following (close behind a slow leader: a short pass)
  follow_min_gap: 4.0             # [m] IDM s0
  follow_max_accel: 2.5           # [m/s²] IDM a_max
  follow_comfortable_decel: 3.0   # [m/s²] IDM b
  speed_horizon: 1.0              # [s] target speed = V + a_IDM · horizon
  pull_out_time: 1.6              # [s] PASS from behind a slower leader: pull out once the bumper gap < Δv · this ...
  pull_out_gap: 6.0               # [m] ... + this (a flying start; until then accelerate in the home lane)
  merge_gap_front: 3.0            # [m] free bumper gap ahead in the home lane to merge back
  merge_gap_rear: 2.0             # [m] free bumper gap behind to merge back ...
  merge_time_rear: 0.5            # [s] ... plus this times the closing speed of the vehicle behind
  abort_speed_drop: 4.0           # [m/s] an abort falls back to this below the vehicle beside

observation:
  vehicles_count: 8               # K nearest vehicles
  longitudinal_range: 400.0       # [m] |Δs| seen (a pass needs ~300 m of free oncoming lane)
  lateral_scale: 10.0             # [m] Δd / scale
  speed_scale: 30.0               # [m/s] ego speed / scale
  relative_speed_scale: 60.0      # [m/s] Δv / scale (oncoming traffic closes at ~50 m/s)
  lane_features: true             # + 15 features: gaps and closing rates ahead / behind in the ego's, left, right lane
  gap_scale: 30.0                 # [m] g₀ of the lane features' bumper gaps, g / (|g| + g₀)
  ttc_scale: 2.0                  # [s] the lane features' closing rates, ttc_scale / TTC
  oncoming_behind: true           # see oncoming vehicles after they have passed the ego (false: left out)

reward:
  K_overtake: 1.0                 # + per vehicle passed
  K_goback: 1.0                   # + on returning to the home lane after a pass
  K_collision: 10.0               # − on collision (terminates)
  K_offroad: 10.0                 # − on leaving the paved road (terminates)
  K_lost_control: 10.0            # − on a spin / |β| > max_sideslip (terminates)
  K_speed: 0.1                    # × speed tracking ∈ [0, 1] per second
  K_oncoming: 0.05                # − per second in the oncoming lane
  K_comfort: 0.05                 # − per second × normalised excess a_y and jerk
  comfort_accel_threshold: 3.0    # [m/s²]
  comfort_jerk_threshold: 5.0     # [m/s³]
  overtake_margin: 5.0            # [m] rear bumper ahead of the passed vehicle's front bumper
  overtake_start_distance: 120.0  # [m] vehicles further ahead are not being passed
  K_progress: 0.0                 # potential-based progress shaping F = γ K Φ(s') − K Φ(s) (0: off)
  progress_distance: 60.0         # [m] D: Φ rises by one over the last D metres of each pass
  progress_pull_out: 0.0          # [passes] Φ's pulling-out term: y (way into the next lane) x closeness
  progress_go_back: 0.0           # [passes] Φ's going-back term: 1 - y while a pass has not gone back
  progress_gamma: 0.995           # γ of the shaping per policy step (= the agent's discount)
  K_headway: 0.0                  # − per second × clip(1 − h / h_min, 0, 1), h the time headway ahead (0: off)
  headway_threshold: 1.0          # [s] h_min: following closer than this costs
  K_ttc: 0.0                      # − per second × clip(1 − TTC / TTC_min, 0, 1), TTC to the nearest oncoming vehicle (0: off)
  ttc_threshold: 3.0              # [s] TTC_min: a time to collision below this costs
