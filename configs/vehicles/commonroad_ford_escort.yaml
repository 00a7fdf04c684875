# CommonRoad vehicle 1 (Ford Escort, front-wheel drive). Mass, inertia, axle distances, tracks and
# CG height are CommonRoad's published values; the rest (roll, tyre, powertrain stand-in) are
# engineering estimates for a car of this class, marked "est.".
name: commonroad_ford_escort
mass: 1225.887                # m [kg] (CommonRoad)
yaw_inertia: 1538.853         # J_z [kg m²] (CommonRoad)
cg_to_front: 0.88392          # a [m] (CommonRoad)
cg_to_rear: 1.50876           # b [m] (CommonRoad)
track_front: 1.389888         # T_f [m] (CommonRoad)
track_rear: 1.423416          # T_r [m] (CommonRoad)
cg_height: 0.557784           # h_g [m] (CommonRoad)
roll_inertia: 244.047         # J_x [kg m²] (CommonRoad sprung-mass roll inertia)
roll_centre_front: 0.06       # est.
roll_centre_rear: 0.10        # est.
roll_stiffness_front: 45000.0 # est.
roll_stiffness_rear: 30000.0  # est.
roll_damping_front: 2500.0    # est.
roll_damping_rear: 1800.0     # est.
wheel_radius: 0.344           # R_0 [m] (CommonRoad)
wheel_inertia: 1.7            # I_w [kg m²] (CommonRoad)
tyre_radial_stiffness: 220000.0  # est.
road_friction: 1.0
drag_area: 0.70               # est.
air_density: 1.2
aero_centre_height: 0.5       # est.
rolling_f0: 0.013
rolling_f2: 6.5e-6
relaxation_long: 0.2
relaxation_lat: 0.5
motor_max_torque: 220.0       # est. (electric stand-in for the petrol engine)
motor_max_power: 66000.0      # est.
motor_max_speed: 1400.0       # est.
gear_ratio: 8.5               # est.
driveline_efficiency: 0.92
brake_max_torque: 5000.0      # est.
brake_balance_front: 0.65
max_steer: 0.5                # δ_max at the road wheel (CommonRoad allows 1.066; 0.5 is ample at road speeds)
max_steer_rate: 0.4           # [rad/s] (CommonRoad v_delta_max)
length: 4.298                 # (CommonRoad)
width: 1.674                  # (CommonRoad)
pacejka_a: [1.55, -55.0, 1750.0, 1900.0, 7.2, 0.014, -0.24, 1.0, -0.03, 0.0, 0.0, 0.0, 0.0, 0.0]
pacejka_b: [1.65, -110.0, 1800.0, 23.3, 410.0, 0.075, 0.0, 0.055, -0.024, 0.0, 0.0]
