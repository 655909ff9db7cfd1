"""Ways in for outside recordings: a labelled RSSI table from another system, a ROS bag's trajectory."""
