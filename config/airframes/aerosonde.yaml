# The Aerosonde small UAV as Beard and McLain give it ("Small Unmanned Aircraft: Theory and
# Practice", Princeton 2012, appendix E; the model rosplane flies). Every value is SI.
# Each entry says where it comes from:
#   bm      - Beard and McLain's appendix E, verbatim
#   derived - computed from their values; how is given beside it
#   assumed - not in the book; the reason is given beside it
# docs/physics.md ("The Aerosonde") says how their model maps onto this one.
name: aerosonde
mass: 13.5                    # kg, bm
inertia:                      # kg m^2, body axes (x forward, y right, z down)
  ixx: 0.8244                 # bm Jx
  iyy: 1.135                  # bm Jy
  izz: 1.759                  # bm Jz
  ixz: 0.1204                 # bm Jxz
mean_aerodynamic_chord: 0.18994  # m, bm c
wing_span: 2.8956             # m, bm b
wing_area: 0.55               # m^2, bm S
# assumed: the book's propeller, T = 0.5 rho S_prop C_prop ((k_motor delta_t)^2 - Va^2) (S_prop
# 0.2027 m^2, C_prop 1, k_motor 80), gives 665 N at full throttle and 35 m/s, five times the weight,
# and this model's thrust does not fall with airspeed. 60 N (thrust over weight 0.45) is a small
# electric UAV's, near the 50 N limit rosplane gives its Aerosonde's motor.
static_thrust: 60.0           # N at sea level, assumed (see above)
thrust_lapse_exponent: 1.0    # assumed: a propeller's thrust at fixed rpm scales with density
aero:
  cl0: 0.28                   # bm C_L_0
  cl_alpha: 3.45              # 1/rad, bm C_L_alpha
  cl_q: 0.0                   # bm C_L_q
  cl_elevator: -0.36          # 1/rad, bm C_L_delta_e (the book's sign)
  cl_max: 1.632               # derived: the peak of the book's blended lift curve (M 50, alpha0 0.4712)
  cl_min: -1.107              # derived: its negative peak
  cd0: 0.0437                 # bm C_D_p: the book's polar is C_D_p + C_L^2 / (pi e AR)
  oswald_efficiency: 0.9      # bm e
  cy_beta: -0.98              # 1/rad, bm C_Y_beta
  cy_rudder: -0.17            # 1/rad, bm C_Y_delta_r
  cm0: -0.02338               # bm C_m_0
  cm_alpha: -0.38             # 1/rad, bm C_m_alpha
  cm_q: -3.6                  # bm C_m_q
  cm_elevator: -0.5           # 1/rad, bm C_m_delta_e
  cl_beta: -0.12              # 1/rad, bm C_ell_beta
  cl_p: -0.26                 # bm C_ell_p
  cl_r: 0.14                  # bm C_ell_r
  cl_aileron: 0.08            # 1/rad, bm C_ell_delta_a
  cl_rudder: 0.105            # 1/rad, bm C_ell_delta_r
  cn_beta: 0.25               # 1/rad, bm C_n_beta
  cn_p: 0.022                 # bm C_n_p
  cn_r: -0.35                 # bm C_n_r
  cn_aileron: 0.06            # 1/rad, bm C_n_delta_a
  cn_rudder: -0.032           # 1/rad, bm C_n_delta_r
limits:
  elevator: 0.3927            # rad (22.5 deg), assumed: rosplane's control-surface limit
  aileron: 0.3927             # rad, assumed: the same
  rudder: 0.3927              # rad, assumed: the same
  max_speed: 45.0             # m/s, assumed: the book flies it at 25-35 m/s
