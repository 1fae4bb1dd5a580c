# The true state of one aircraft, as the world integrates it.
# Frames: `map` is ENU (x east, y north, z up, metres, REP-103); `body` is FLU (x forward, y left,
# z up), the ROS convention; the flight-dynamics angles below are the usual aerospace ones.

# stamp: simulated time; frame_id: map
std_msgs/Header header
# aircraft id from the scenario file
string id

# position of the centre of mass in map (ENU), m
geometry_msgs/Point position
# velocity of the centre of mass in map (ENU), m/s
geometry_msgs/Vector3 velocity
# attitude: rotation from body (FLU) to map (ENU), unit quaternion
geometry_msgs/Quaternion orientation
# angular velocity in body (FLU), rad/s
geometry_msgs/Vector3 angular_velocity

# true airspeed (no wind), m/s
float64 airspeed
# angle of attack, rad (positive nose up relative to the airflow)
float64 alpha
# sideslip angle, rad (positive: wind from the right)
float64 beta
# normal load factor: aerodynamic force along body -z(FRD) over weight, g (1 in level flight)
float64 load_factor
# Euler angles (aerospace z-y-x, NED/FRD): bank (roll) rad right wing down positive,
# pitch rad nose up positive, heading rad clockwise from north in [0, 2 pi)
float64 bank
float64 pitch
float64 heading
# flight-path angle: climb angle of the velocity vector, rad
float64 flight_path_angle

# surfaces as flown, rad (elevator positive trailing edge down, aileron positive right roll,
# rudder positive trailing edge left), throttle as a fraction of available thrust [0, 1]
float64 elevator
float64 aileron
float64 rudder
float64 throttle
# thrust produced, N
float64 thrust

# autopilot mode: one of AircraftCommand's MODE_* constants
uint8 mode
# maneuver style id being flown (empty when holding course)
string maneuver

# What the aircraft's onboard computer reads of its own autopilot, filled only at the instants
# agents have work (the ticks announced on world/tick), else 0 and empty:
# world step index of this instant (time = tick * step)
uint64 tick
# the dynamics state (fwca_core.dynamics X_*: NED/FRD, SI, with the autopilot's integrator
# states), STATE_SIZE values
float64[] dynamics_state
# the autopilot command row being flown and the plan's hold row (dynamics C_*), COMMAND_SIZE each
float64[] command
float64[] plan
# the gust its air data read: the turbulence's air velocity in body axes (FRD, dynamics P_GUST_*),
# m/s, 3 values (0 in calm air)
float64[] gust
