"""Robot models: MJCF files composed with the scene, seen by MuJoCo, Pinocchio and CasADi."""
