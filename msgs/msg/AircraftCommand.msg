# An autopilot command addressed to one aircraft (published on /<id>/command).

uint8 MODE_HOLD=0
# MODE_HOLD: fly wings level (or the bank a heading change needs) on heading `heading`,
# holding altitude `altitude` when `flight_path_angle` is 0, else that climb angle.
uint8 MODE_MANEUVER=1
# MODE_MANEUVER: roll by `bank_increment` from the bank at the moment the command arrives, then
# hold that bank while tracking normal load factor `load_factor` (or the load factor at the
# moment the command arrives when `hold_load_factor` is true: the paper's "maintain").

# stamp: simulated time the command was issued; frame_id unused
std_msgs/Header header
# aircraft id this command is for (must match the namespace it is published in)
string id
uint8 mode

# MODE_HOLD: heading, rad clockwise from north
float64 heading
# MODE_HOLD: altitude to hold, m above the map origin (z of ENU)
float64 altitude
# MODE_HOLD: flight-path angle to hold, rad; 0 means hold `altitude`
float64 flight_path_angle

# MODE_MANEUVER: bank change from the current bank, rad (positive right wing down)
float64 bank_increment
# MODE_MANEUVER: normal load factor to track, g
float64 load_factor
# MODE_MANEUVER: true to hold the load factor flown when the command arrives
bool hold_load_factor
# MODE_MANEUVER: steepest climb or dive the maneuver may reach, rad (0: no limit, the paper's);
# the load factor is bounded to what the hold's flight-path law asks for at +-this
float64 flight_path_limit
# maneuver style id (e.g. roll_pull_+90), for the record
string maneuver
# the epoch of the agent process that sent it (0, one more at each restart); the world drops a
# command from an epoch older than the agent's latest
uint32 epoch
