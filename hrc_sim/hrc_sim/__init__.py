"""PyBullet human-robot collaboration world and the sim node standing in for a Panda."""
