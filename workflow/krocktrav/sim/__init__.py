"""Simulation: the Krock robot and its gait in PyBullet, simulation jobs to MCAP, pictures."""
