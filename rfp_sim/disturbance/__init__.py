"""Disturbances: end-effector force profiles, their specs by name, push directions."""
