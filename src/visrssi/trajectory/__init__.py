"""Labels from the robot's own localisation: trajectory files, their labels, and exports into them."""
