# A module that finished after its deadline (realtime mode), on /<id>/deadline_missed.

# stamp: simulated time of the tick the module ran for
std_msgs/Header header
string id
# module name: threat_management, generation, prediction, evaluation, activation
string module
# how late it finished, s of wall-clock time past the tick's deadline
float64 lateness
