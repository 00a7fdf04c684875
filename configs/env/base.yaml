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

action:
  type: continuous                # continuous: Box(-1, 1, (2,)) [steer, pedal]; discrete: 5 meta-actions
  steer_scale: 0.06               # [rad] road-wheel command at action[0] = ±1 (≈ 12 m/s² at 25 m/s)
  target_speeds: [15.0, 20.0, 25.0, 30.0]  # [m/s] FASTER / SLOWER (discrete)
  lateral_time_constant: 1.0      # [s] lane controller v_lat = Δd / τ_lat (discrete)
  max_lateral_speed: 1.5          # [m/s]
  heading_time_constant: 0.3      # [s]
  max_lateral_accel: 4.0          # [m/s²] steering cap of the lane controller
  speed_gain: 0.5                 # [1/(m/s)] pedal per m/s of speed error
  max_brake_pedal: 0.4            # speed controller brakes at most -0.4 (≈ 5 m/s²; more spins the car in a lane change)

observation:
  vehicles_count: 8               # K nearest vehicles
  longitudinal_range: 400.0       # [m] |Δs| seen (a pass needs ~300 m of free oncoming lane)
  lateral_scale: 10.0             # [m] Δd / scale
  speed_scale: 30.0               # [m/s] ego speed / scale
  relative_speed_scale: 60.0      # [m/s] Δv / scale (oncoming traffic closes at ~50 m/s)
  lane_features: true             # + 15 features: gaps and closing rates ahead / behind in the ego's, left, right lane
  gap_scale: 30.0                 # [m] g₀ of the lane features' bumper gaps, g / (|g| + g₀)
  ttc_scale: 2.0                  # [s] the lane features' closing rates, ttc_scale / TTC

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
