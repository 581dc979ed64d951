"""Localization from the world's images with SFA: Fourier features, the reordered training
sequence, the regression to (x, y), the baselines, the paper's experiment, the robot's
per-frame localizer and its timing.
"""
