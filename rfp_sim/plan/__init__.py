"""Plans: the trajectory, its file and metadata, limits, margins and static torques."""
