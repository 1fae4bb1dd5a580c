"""fwca core: physics, scenarios and the collision-avoidance algorithm, with no ROS import."""
