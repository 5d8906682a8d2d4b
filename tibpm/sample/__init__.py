"""The sample, in numpy, before Taichi starts: packings, bonding, the bonded system and the
periodic image on its axes."""
