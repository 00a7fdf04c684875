# Default ego vehicle: a compact front-wheel-drive electric car (vehicle-models.md section 4).
# Engineering estimates, SI units. The DSTP tyre keys (dstp_*) are left out on purpose: they are
# derived from pacejka_a at the static axle loads, so that the DSTP and the full model share one tyre.
name: compact_ev
mass: 1500.0                  # m [kg]
yaw_inertia: 2300.0           # J_z [kg m²]
cg_to_front: 1.04             # a [m]
cg_to_rear: 1.56              # b [m]
track_front: 1.50             # T_f [m]
track_rear: 1.50              # T_r [m]
cg_height: 0.52               # h_g [m]
roll_inertia: 450.0           # J_x [kg m²]
roll_centre_front: 0.08       # h_rc,f [m]
roll_centre_rear: 0.12        # h_rc,r [m]
roll_stiffness_front: 57000.0 # K_f [N m/rad]
roll_stiffness_rear: 38000.0  # K_r [N m/rad]
roll_damping_front: 3000.0    # C_f [N m s/rad]
roll_damping_rear: 2100.0     # C_r [N m s/rad]
wheel_radius: 0.31            # R_0 [m]
wheel_inertia: 1.0            # I_w [kg m²]
tyre_radial_stiffness: 250000.0  # k_z [N/m]
road_friction: 1.0            # λ_μ: 1.0 dry asphalt, ~0.5 wet, ~0.1 ice
drag_area: 0.65               # C_x A_f [m²]
air_density: 1.2              # ρ [kg/m³]
aero_centre_height: 0.5       # h_a [m]
rolling_f0: 0.013             # f0 [-]
rolling_f2: 6.5e-6            # f2 [s²/m²]
relaxation_long: 0.2          # L_rel,L [m]
relaxation_lat: 0.5           # L_rel,T [m]
motor_max_torque: 320.0       # T_max [N m]
motor_max_power: 110000.0     # P_max [W]
motor_max_speed: 1800.0       # [rad/s] (17 200 rpm; above the 1 530 rad/s of the 208 km/h top speed)
gear_ratio: 8.19              # i_g
driveline_efficiency: 0.95    # η
brake_max_torque: 6000.0      # C_b,max [N m], all four wheels
brake_balance_front: 0.6
max_steer: 0.5                # δ_max [rad] at the road wheel
max_steer_rate: 0.5           # [rad/s] at the road wheel
length: 4.3                   # body [m]
width: 1.8                    # body [m]
# Pacejka '89 (F_z in kN, α in deg, σ in %): the VDrift touring set with the offsets
# a9, a10, a12, a13, b9, b10 set to 0 so that the car runs straight. The published set, offsets
# included, is in compact_ev_published_tyre.yaml.
pacejka_a: [1.55, -55.0, 1750.0, 1900.0, 7.2, 0.014, -0.24, 1.0, -0.03, 0.0, 0.0, 0.0, 0.0, 0.0]
pacejka_b: [1.65, -110.0, 1800.0, 23.3, 410.0, 0.075, 0.0, 0.055, -0.024, 0.0, 0.0]
