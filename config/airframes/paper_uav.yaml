# The paper's UAV (Wan, Tang and Lao, Table 2) as a 6DOF airframe.
# Every value is SI (kg, m, s, rad, N). Each entry says where it comes from:
#   table2  - the paper's Table 2, verbatim
#   assumed - not in the paper; the reason is given beside it
# See docs/physics.md for why the assumed wing area and CLmax are what they are.
name: paper_uav
mass: 4536.0                  # kg, table2
inertia:                      # kg m^2, body axes (x forward, y right, z down)
  ixx: 35926.5                # table2 roll moment of inertia
  iyy: 33940.7                # table2 pitch moment of inertia
  izz: 67085.5                # table2 yaw moment of inertia
  ixz: 3418.17                # table2 "north-high product of inertia" (ALGORITHM.md: it is Ixz)
mean_aerodynamic_chord: 2.14  # m, table2
wing_span: 10.4               # m, table2
# assumed: Table 2 has no wing area. span * MAC = 22.3 m^2 would need CL = 3.5 for the paper's +5 g
# at 80 m/s and 3248 m (ALGORITHM.md). 50 m^2 with CLmax 1.8 gives CL*S = 90 m^2 > 78.5 m^2 needed:
# +5 g is flyable down to about 75 m/s at 3248 m, and stall limits it below that.
wing_area: 50.0               # m^2, assumed (see above)
static_thrust: 26243.2        # N at sea level, table2; scaled with density ratio at altitude
thrust_lapse_exponent: 1.0    # assumed: T_max = static_thrust * (rho / rho0)^1, a turbojet's lapse
aero:
  cl0: 0.1095                 # table2 zero-AoA lift coefficient
  cl_alpha: 3.5               # 1/rad, assumed: low-aspect-ratio wing (AR = b^2/S = 2.2); Helmbold ~2.8
  cl_q: 3.0                   # per unit q c / 2V, assumed typical
  cl_elevator: 0.3            # 1/rad, assumed typical
  cl_max: 1.8                 # assumed: stall; see wing_area
  cl_min: -0.9                # assumed: negative stall
  cd0: 0.0255                 # table2 parasite drag coefficient
  oswald_efficiency: 0.8      # assumed: induced drag k = 1 / (pi e AR)
  cy_beta: -0.7162            # 1/rad, table2 side-force coefficient (read as the beta derivative)
  cy_rudder: 0.15             # 1/rad, assumed typical
  cm0: 0.0                    # table2 zero-AoA moment coefficient
  cm_alpha: -0.8              # 1/rad, assumed: statically stable, short period ~3 rad/s at 80 m/s
  cm_q: -10.0                 # per unit q c / 2V, assumed: short period damping ratio ~0.6
  cm_elevator: -1.2           # 1/rad, assumed: trims alpha up to stall within the elevator limit
  cl_beta: -0.0918            # 1/rad, table2 rolling moment coefficient (dihedral effect, Cl_beta)
  cl_p: -0.45                 # per unit p b / 2V, assumed typical roll damping
  cl_r: 0.10                  # per unit r b / 2V, assumed typical
  cl_aileron: 0.20            # 1/rad, assumed: about 120 deg/s steady roll rate at 80 m/s
  cl_rudder: 0.01             # 1/rad, assumed typical
  cn_beta: 0.1194             # 1/rad, table2 yaw moment coefficient (weathercock stability)
  cn_p: -0.03                 # per unit p b / 2V, assumed typical
  cn_r: -0.25                 # per unit r b / 2V, assumed typical yaw damping
  cn_aileron: 0.0             # 1/rad, assumed: no adverse yaw
  cn_rudder: -0.09            # 1/rad, assumed typical
limits:
  elevator: 0.436             # rad (25 deg), assumed
  aileron: 0.349              # rad (20 deg), assumed
  rudder: 0.436               # rad (25 deg), assumed
  max_speed: 120.0            # m/s, assumed: the paper's UAVs fly below 100 m/s (section 8)
