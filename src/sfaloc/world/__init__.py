"""The simulated world and its camera: the garden, its conditions, the robot's route, the
renderer, the panorama unwrapping and the stored dataset (the first links of the paper's chain).

Knows nothing of SFA or localization; :mod:`sfaloc.sfa` knows nothing of it.
"""
