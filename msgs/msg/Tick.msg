# The world's announcement of one simulated instant at which agents have work (world/tick).
# It carries the surveillance picture every agent may know: each aircraft's position and
# velocity, nothing of its autopilot. Each agent reads its own aircraft's onboard state from
# <id>/state (AircraftState with `tick` and the onboard arrays filled). In lockstep mode the
# world waits for every agent's TickDone before it advances past this instant.

# stamp: the simulated time of this instant; frame_id: map
std_msgs/Header header
# world step index of this instant (time = tick * step)
uint64 tick
# agents of the graph, and how many messages each had published on /datalink before this
# instant (its sequence numbers 1..n); an agent starts the tick once it has received all of them
# (lockstep: every agent works on the same messages, whatever the machine's load)
string[] agents
uint64[] datalink_published
# the epoch of each agent's process that the count above is of (0, one more at each restart)
uint32[] epochs
# aircraft ids, scenario order; the arrays below follow it
string[] ids
# positions (x, y, z) m and velocities (x, y, z) m/s in map (ENU), 3 per aircraft
float64[] positions
float64[] velocities
# whether each aircraft has a datalink
bool[] cooperative
# wing spans, m
float64[] wing_spans
