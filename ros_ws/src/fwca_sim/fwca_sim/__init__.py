"""fwca ROS 2 nodes: thin wrappers that convert messages, own timers, QoS and parameters."""
