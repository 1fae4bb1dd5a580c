# An agent's report that it has done the work due at one tick (/lockstep/done).

# aircraft id of the agent
string id
# the tick it finished
uint64 tick
# how many commands it has published on /<id>/command so far (the world waits for them)
uint64 commands_sent
# how many messages it has published on /datalink so far
uint64 datalink_sent
# the agent process's epoch (0, one more at each restart); the counts above are of this epoch
uint32 epoch
