# CommonRoad vehicle 1 (Ford Escort, front-wheel drive): commonroad-vehicle-models 3.0.2,
# `from vehiclemodels.parameters_vehicle1 import parameters_vehicle1` (names below are its fields).
# Every parameter our models share with CommonRoad's is CommonRoad's, computed or fitted by
# scripts/fit_commonroad_escort.py (run it to reproduce them; tests/test_commonroad.py checks them).
#
# Tyre and friction: pacejka_a / pacejka_b are least-squares fits of CommonRoad's pure-slip tyre
# (vehiclemodels.utils.tire_model, camber 0, its `tire` parameters) over the slip and over 0.5-1.5 x
# the static wheel loads. That tyre is self-similar in the load (peak mu = p_dy1 = 1.0489, cornering
# stiffness K_y = -p_ky1 F_z = 21.92 F_z per rad), which our '89 form reaches with a4 -> infinity:
# a4 is held at 1000 kN (departure (F_z/a4)^2 < 4e-5). CommonRoad's single-track model takes its
# friction and cornering stiffnesses from the same parameters (mu = p_dy1, C_Sf = C_Sr =
# -p_ky1 / p_dy1), so the DSTP keys are left to be derived from pacejka_a at the static loads: that
# gives mu_f = mu_r = 1.0489 and axle cornering stiffnesses 21.92 F_zi (166.2 / 97.4 kN/rad) within
# 0.001 %, i.e. CommonRoad's ST linear tyre and its MB tyre at once, and a neutral-steer car
# (understeer gradient 0, as CommonRoad's: a C_f = b C_r). No reconciliation is needed; the DSTP
# differs from CommonRoad's ST only in saturating (Pacejka shape C = p_cy1, E = p_ey1 of the MB tyre)
# where the ST stays linear.
# Longitudinal: our slip sigma = 1 - V/(R w) in traction differs from CommonRoad's kappa = R w/V - 1,
# so the fit compares the same wheel states; the fitted set matches the peaks (1.1737 vs 1.1739) and
# the slip stiffness at 0 to +0.8 %, but slides at 0.74 (locked wheel) and 0.74 (spinning, sigma =
# 0.98) against CommonRoad's 0.84 and 0.63 (the RMS residual is 4.4 % of the peak; see the script).
#
# Not matched (CommonRoad has no such parameter, or our models have no such mechanism):
# - powertrain: CommonRoad has no motor map, only acceleration limits (a_max = 11.5 m/s^2,
#   a <= a_max v_switch / v above v_switch = 4.755 m/s, v_max = 45.8 m/s); motor torque, gear ratio
#   and efficiency are estimates; the power and cut-off speed are set to those limits (below).
# - aerodynamics and rolling resistance: CommonRoad's models have none; ours are estimates. The
#   drag acts at ground level (aero_centre_height 0) so that it moves no load between the axles:
#   CommonRoad's axle loads carry none, and 0.5 m would make the DSTP understeer (yaw gain -4.7 % at
#   30 m/s against CommonRoad's ST).
# - relaxation lengths (CommonRoad's tyres have no lag), the low-speed blend (CommonRoad switches to
#   its kinematic model below 0.1 m/s), the combined-slip rule (CommonRoad: combined-slip Magic
#   Formula; ours: friction ellipse), camber (CommonRoad: suspension-dependent camber and camber
#   shifts; ours: none), CommonRoad's offsets p_hx1, p_vx1 (kept 0: a car that runs straight),
#   lateral compliance of the suspension (K_ras, K_lt), unsprung masses and the roll of the axles.
# - wheel_radius: CommonRoad's R_w is a constant rolling radius; ours is the unloaded radius and the
#   full model's rolling radius R_0 - F_z/k_z is 2 cm less at the static front load.
# - cg_height: CommonRoad's ST model takes its load transfer under acceleration from the sprung
#   mass' CG height h_s = 0.594 m; we use the total mass' h_cg for both models.
# - steering: CommonRoad's curvature-rate limits (kappa_dot_max, kappa_dot_dot_max) have no
#   counterpart; the angle and rate limits are CommonRoad's.
name: commonroad_ford_escort
mass: 1225.8878               # m [kg] (CommonRoad m)
yaw_inertia: 1538.8534        # J_z [kg m²] (CommonRoad I_z)
cg_to_front: 0.88392          # a [m] (CommonRoad a)
cg_to_rear: 1.50876           # b [m] (CommonRoad b)
track_front: 1.389888         # T_f [m] (CommonRoad T_f)
track_rear: 1.423416          # T_r [m] (CommonRoad T_r)
cg_height: 0.557784           # h_g [m] (CommonRoad h_cg)
roll_inertia: 244.047         # J_x [kg m²] (CommonRoad sprung-mass roll inertia I_Phi_s)
roll_centre_front: 0.0        # h_rc,f [m] (CommonRoad h_raf: roll axis at the ground)
roll_centre_rear: 0.0         # h_rc,r [m] (CommonRoad h_rar)
# Roll stiffness of the body against the ground: suspension springs T²/2 K_s plus the auxiliary
# (anti-roll) torsion spring -K_ts (CommonRoad's sign: negative stiffens), in series with the tyres'
# vertical stiffness T²/2 K_zt (our tyres are rigid in roll): front 34 032 (susp.) and 183 313
# (tyres), rear 22 184 and 192 264 N m/rad.
roll_stiffness_front: 28703.1 # K_f [N m/rad] (CommonRoad K_sf, K_tsf, K_zt, T_f; see above)
roll_stiffness_rear: 19889.3  # K_r [N m/rad] (CommonRoad K_sr, K_tsr, K_zt, T_r)
# Roll damping: the dampers T²/2 K_sd (1409.6 / 1478.4 N m s/rad) seen through the tyre in series,
# low-frequency equivalent C_s (K_t / (K_s + K_t))².
roll_damping_front: 1002.7    # C_f [N m s/rad] (CommonRoad K_sdf, T_f, with the tyre in series)
roll_damping_rear: 1188.4     # C_r [N m s/rad] (CommonRoad K_sdr, T_r, with the tyre in series)
wheel_radius: 0.344           # R_0 [m] (CommonRoad R_w)
wheel_inertia: 1.7            # I_w [kg m²] (CommonRoad I_y_w)
tyre_radial_stiffness: 189785.5  # k_z [N/m] (CommonRoad K_zt)
road_friction: 1.0            # λ_μ (CommonRoad's scaling factors are all 1)
drag_area: 0.70               # est. (CommonRoad has no aerodynamics)
air_density: 1.2              # est.
aero_centre_height: 0.0       # h_a [m]: drag moves no axle load, as in CommonRoad (see the header)
rolling_f0: 0.013             # est. (CommonRoad has no rolling resistance)
rolling_f2: 6.5e-6            # est.
relaxation_long: 0.2          # est. (CommonRoad's tyres have no relaxation)
relaxation_lat: 0.5           # est.
motor_max_torque: 220.0       # est. (electric stand-in; CommonRoad's a_max = 11.5 m/s² exceeds the front grip)
motor_max_power: 72864.0      # [W]: η P_max = m a_max v_switch = 67.03 kW at the wheels (CommonRoad's limit a <= a_max v_switch / v)
motor_max_speed: 1131.7       # [rad/s]: i_g v_max / R_0, cut-off at CommonRoad's v_max = 45.8 m/s
gear_ratio: 8.5               # est.
driveline_efficiency: 0.92    # est.
brake_max_torque: 4849.6      # C_b,max [N m] = m R_w a_max (CommonRoad: T_B = m R_w u_2, u_2 >= -a_max)
brake_balance_front: 0.76     # (CommonRoad T_sb)
max_steer: 0.91               # δ_max [rad] at the road wheel (CommonRoad vehicle 1 steering.max)
max_steer_rate: 0.4           # [rad/s] (CommonRoad steering.v_max)
length: 4.298                 # [m] (CommonRoad l)
width: 1.674                  # [m] (CommonRoad w)
# Fitted to CommonRoad's pure-slip tyre by scripts/fit_commonroad_escort.py (F_z in kN, α in deg):
# RMS residual of F_y/F_z 1.1e-6 (C = a0 = p_cy1, D = a2 F_z = 1000 p_dy1 F_z, E = a7 ≈ p_ey1,
# BCD ≈ 2 a3 F_z / a4 = -p_ky1 F_z in N/deg); a5, a8, a11 unused, offsets a9, a10, a12, a13 = 0.
pacejka_a: [1.3507, 0.00030736986, 1048.8991, 191290.17, 1000.0, 0.0, -2.6817878e-05, -0.0073915789,
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
# σ in %: RMS residual of F_x/F_z 0.051 (0.013 for |σ| <= 0.25); b5 held at 0, offsets b9, b10 = 0.
pacejka_b: [1.7318509, -0.0001830155, 1173.7159, -0.00042437075, 224.83516, 0.0, -5.3307587e-08,
            -6.0242712e-07, 0.46622889, 0.0, 0.0]
