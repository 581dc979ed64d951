"""MDP must import and train through the project's single compatibility module."""
import numpy as np


def test_mdp_sfanode_trains_through_compat(rng):
    from sfaloc.sfa.mdp_compat import mdp

    t = np.linspace(0, 2 * np.pi, 2000)
    slow = np.sin(t)
    x = np.column_stack([slow + 0.1 * rng.standard_normal(t.size), rng.standard_normal(t.size)])
    node = mdp.nodes.SFANode(output_dim=1)
    node.train(x)
    node.stop_training()
    y = node.execute(x)[:, 0]
    assert abs(np.corrcoef(y, slow)[0, 1]) > 0.99
    assert mdp.__version__ == "3.6"
