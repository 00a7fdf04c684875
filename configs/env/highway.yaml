# Highway scenario: three lanes in one direction, keep-right rule (overtaking-task.md, Roads).
# The reference line is the middle of the carriageway: lanes at d = -3.75, 0, +3.75 m (0 = right).
# Other top-level sections (reward:, episode:, ...) belong to their own loaders.
road:
  kind: highway
  lanes_forward: 3              # lanes 0 (rightmost, home lane) .. 2
  lanes_oncoming: 0             # separated carriageway: no oncoming traffic
  lane_width: 3.75              # w [m]
  shoulder_width: 0.5           # paved shoulder each side [m]
  speed_limit: 36.1             # v_lim [m/s] (130 km/h)
  segment_lengths: [10000.0]    # reference-line segments [m]
  segment_curvatures: [0.0]     # κ of each segment [1/m]
  origin: [0.0, 0.0, 0.0]       # X [m], Y [m], heading [rad] at s = 0

traffic:
  # IDM: a = a_max [1 - (v/v0)^δ - (s*/s)²], s* = s0 + max(0, v T + v Δv / (2 sqrt(a_max b)))
  max_acceleration: 3.0           # a_max [m/s²]
  comfortable_deceleration: 5.0   # b [m/s²]
  time_headway: [1.5, 1.5]        # T range [s]
  min_gap: 5.0                    # s0 [m]
  delta: [3.5, 4.5]               # δ range [-]
  acceleration_limit: 6.0         # |a| clip [m/s²]
  # MOBIL, European keep-right variant
  politeness: 0.0                 # p [-]
  lane_change_threshold: 0.2      # Δa_th [m/s²]
  max_imposed_braking: 2.0        # b_safe [m/s²]
  keep_right_bias: 0.3            # Δa_bias [m/s²]: right is easier, left harder
  lane_change_duration: 3.0       # T_lc [s]
  lane_change_cooldown: 2.0       # [s]
  lane_change_min_gap: 1.0        # [m]
  overtaking_in_oncoming_lane: false
  overtake_sight_distance: 400.0  # [m] (unused without oncoming lanes)
  # Vehicle classes
  car_size: [4.5, 1.8]            # length, width [m]
  truck_size: [12.0, 2.5]         # length, width [m]
  car_desired_speed: [27.0, 36.0]           # v0 of cars [m/s] (97-130 km/h)
  truck_desired_speed: [22.0, 25.0]         # v0 of trucks [m/s] (79-90 km/h)
  oncoming_car_desired_speed: [27.0, 36.0]  # [m/s] (unused)
  truck_fraction: 0.15            # [-]
  oncoming_truck_fraction: 0.0    # [-]
  # Density and recycling around the ego
  density: 15.0                   # [veh/km/lane] (IDM gaps at ~27 m/s hold about this much)
  oncoming_density: 0.0           # [veh/km/lane]
  range_behind: 250.0             # [m]
  range_ahead: 400.0              # [m]
  spawn_margin: 10.0              # [m]
  spawn_jitter: 100.0             # [m]
  spawn_max_braking: 2.0          # [m/s²]
  max_spawns_per_step: 2          # [-]
  oncoming_respawn_delay: 0.0     # [s] (no oncoming lanes on the highway)
  ego_lane_overlap: 0.25          # [m]
