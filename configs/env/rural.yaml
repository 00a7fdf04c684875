# Rural scenario: a two-way road with one lane per direction (overtaking-task.md, Roads / Traffic).
# The ego overtakes slow leaders (mostly trucks and slow cars) through the oncoming lane.
# Other top-level sections (reward:, episode:, ...) belong to their own loaders.
road:
  kind: rural
  lanes_forward: 1              # lane 0, the home lane, at d = -1.75 m
  lanes_oncoming: 1             # lane 1, oncoming traffic (direction -1), at d = +1.75 m
  lane_width: 3.5               # w [m]
  shoulder_width: 0.5           # paved shoulder each side [m]
  speed_limit: 25.0             # v_lim [m/s] (90 km/h)
  segment_lengths: [5000.0]     # reference-line segments [m] (straight by default)
  segment_curvatures: [0.0]     # κ of each segment [1/m], > 0 turns left
  origin: [0.0, 0.0, 0.0]       # X [m], Y [m], heading [rad] at s = 0

traffic:
  # IDM: a = a_max [1 - (v/v0)^δ - (s*/s)²], s* = s0 + max(0, v T + v Δv / (2 sqrt(a_max b)))
  max_acceleration: 3.0           # a_max [m/s²]
  comfortable_deceleration: 5.0   # b [m/s²]
  time_headway: [1.5, 1.5]        # T range [s], drawn per vehicle
  min_gap: 5.0                    # s0, bumper to bumper [m]
  delta: [3.5, 4.5]               # δ range [-], drawn per vehicle
  acceleration_limit: 6.0         # |a| clip [m/s²]
  # MOBIL
  politeness: 0.0                 # p [-]
  lane_change_threshold: 0.2      # Δa_th [m/s²]
  max_imposed_braking: 2.0        # b_safe [m/s²]
  keep_right_bias: 0.3            # Δa_bias [m/s²] (only matters if traffic may overtake)
  lane_change_duration: 4.0       # T_lc of the lateral profile [s]
  lane_change_cooldown: 2.0       # [s]
  lane_change_min_gap: 1.0        # bumper gap to the new leader and follower [m]
  overtaking_in_oncoming_lane: false  # traffic does not overtake on the rural road
  overtake_sight_distance: 400.0  # free oncoming lane needed to start a pass, if allowed [m]
  # Vehicle classes: slow leaders in the home lane, normal speeds oncoming
  car_size: [4.5, 1.8]            # length, width [m]
  truck_size: [12.0, 2.5]         # length, width [m]
  car_desired_speed: [16.0, 22.0]           # v0 of home-lane cars [m/s] (58-79 km/h)
  truck_desired_speed: [15.0, 20.0]         # v0 of trucks [m/s] (54-72 km/h)
  oncoming_car_desired_speed: [20.0, 25.0]  # v0 of oncoming cars [m/s]
  truck_fraction: 0.6             # share of trucks in the home lane [-]
  oncoming_truck_fraction: 0.2    # share of trucks oncoming [-]
  # Density and recycling around the ego
  density: 8.0                    # home lane [veh/km/lane]
  oncoming_density: 3.0           # oncoming lane [veh/km/lane]: a light rural road (~240 veh/h); at 8 the rule-based baseline finds a safe gap in 6.5 % of episodes, at 4 in 43 %, at 3 in 97 %
  range_behind: 250.0             # recycled ahead when further behind the ego [m]
  range_ahead: 400.0              # recycled behind when further ahead [m]
  spawn_margin: 10.0              # recycled vehicles appear this far inside the range end [m]
  spawn_jitter: 60.0              # plus up to this much, uniformly [m]
  spawn_max_braking: 2.0          # a spawn forces no one to brake harder [m/s²]
  max_spawns_per_step: 2          # recycling attempts per step [-]
  oncoming_respawn_delay: 0.0     # mean extra wait [s] of a recycled oncoming vehicle (0: none; a curriculum thins the flow with it)
  ego_lane_overlap: 0.25          # the ego counts in a lane it enters by more than this [m]
