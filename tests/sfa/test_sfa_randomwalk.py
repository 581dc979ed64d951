"""Known answer (Franzius, Sprekeler & Wiskott 2007): for a random walk on [0, L] the slowest
functions of position are cos(j pi s / L). SFA on a rich function basis of the position must
find them, in order."""
import numpy as np

from sfaloc.sfa import LinearSFA


def test_random_walk_gives_cosine_features(rng):
    L, T = 1.0, 60000
    s = np.empty(T)
    s[0] = 0.5
    steps = 0.01 * rng.standard_normal(T - 1)
    for t in range(1, T):  # reflecting boundaries
        v = s[t - 1] + steps[t - 1]
        s[t] = -v if v < 0 else (2 * L - v if v > L else v)
    # Input: 40 Gaussian tuning curves of the position (a "place-cell" code of s).
    centres = np.linspace(0, L, 40)
    x = np.exp(-((s[:, None] - centres[None, :]) ** 2) / (2 * 0.04 ** 2))
    y = LinearSFA(output_dim=3).fit(x).transform(x)
    for j in range(3):
        target = np.cos((j + 1) * np.pi * s / L)
        assert abs(np.corrcoef(y[:, j], target)[0, 1]) > 0.98, j
