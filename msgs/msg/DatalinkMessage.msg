# One agent's planned trajectories, shared on the datalink topic /datalink at 10 Hz.
# Every receiving agent passes it through the core's channel model (latency, jitter, loss) before
# its modules see it. Positions are map (ENU) metres; point k of a trajectory is at
# header.stamp + (k + 1) * horizon / points. The fixed-size fields come first so that a receiver
# can read sender, sequence, stamp, position and signature without decoding the trajectories.

# stamp: simulated time the trajectories were predicted at; frame_id: map
std_msgs/Header header
# sender's aircraft id
string sender
# sender's message counter, increasing by 1 per message from 1 in each epoch
uint64 sequence
# the sender's epoch: 0 for its agent's first process, one more at each restart
# (run --restart-agents); (epoch, sequence) orders its messages, sequence restarting at 1
uint32 epoch
# sender's position (m) and velocity (m/s) in map (ENU) at header.stamp
geometry_msgs/Point position
geometry_msgs/Vector3 velocity
# sender's wing span, m
float64 wing_span
# datalink authentication (docs/formats.md, "Datalink authentication"): the signer's key id (the
# first 8 bytes of SHA-256 of its Ed25519 public key) and its Ed25519 signature over the message's
# CDR bytes, encapsulation included, without these 64 signature bytes; all zero when unsigned
uint8[8] key_id
uint8[64] signature
# sender's preferred maneuver (its tag); empty before its first evaluation
string tag
# maneuver the sender is flying; empty when none
string active
# ids of the three maneuvers, in the order of the trajectories below
string[] maneuvers
# the candidate trajectories: maneuvers x points x (x, y, z), m, row-major
float64[] positions
# what the sender flies if nothing changes: points x (x, y, z), m
float64[] current
# while the sender flies a maneuver, its way back to its plan: points x (x, y, z), m; else empty
float64[] recovery
# what the sender's collision-avoidance strategy shares beyond the fields above (its intents,
# versions): `intent_format` names it as '<strategy>/<version>' ('' when the strategy sends
# none); `intent` is the strategy's own encoding, documented with the strategy (docs/algorithm.md)
string intent_format
uint8[] intent
