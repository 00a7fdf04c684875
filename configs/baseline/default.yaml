# The rule-based driver's own constants (agents/baseline.py, RuleBasedAgent); every key is required.
# Its car-following and pass constants are the env's, read from the env config's `action` block
# (follow_time_headway for the run-up behind a slow leader, follow_min_gap, follow_max_accel,
# follow_comfortable_decel, speed_horizon, pull_out_time, pull_out_gap, pass_overspeed,
# abort_speed_drop): one tuning, that of the manoeuvre controllers.
time_headway: 1.2                 # [s] IDM headway T while following a leader it does not pass
overspeed: 0.0                    # [m/s] v_des = speed limit + this
pass_accel: 3.0                   # [m/s²] ego acceleration assumed by the gap check
slow_margin: 1.5                  # [m/s] a leader slower than v_des − this is worth passing
consider_distance: 60.0           # [m] bumper gap under which a leader is considered for a pass
return_margin: 2.0                # [m] ego rear ahead of the passed vehicle's front before returning
platoon_gap: 18.0                 # [m] home-lane vehicles closer together than this are passed as one
lane_change_time: 1.5             # [s] until the ego is out of the passing lane when returning
safety_time: 0.5                  # [s] extra time margin of the gap check (to start a pass)
safety_gap: 10.0                  # [m] distance left to an oncoming vehicle at the end of the pass
committed_lane_change_share: 0.7  # [-] share of lane_change_time counted once a pass is under way
committed_gap: 3.0                # [m] safety_gap once a pass is under way
oncoming_brake: 3.0               # [m/s²] braking assumed of an oncoming vehicle, to start a pass
committed_oncoming_brake: 6.0     # [m/s²] the same once under way
max_brake: 0.5                    # [-] pedal ≥ −this (continuous actions): braking hard while steering spins
check_unseen: false               # assume an oncoming vehicle just beyond the observation range
