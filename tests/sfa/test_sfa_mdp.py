"""Equality with MDP (the library the paper's authors used) on the same data, up to sign."""
from __future__ import annotations

import warnings

import numpy as np
from scipy.ndimage import gaussian_filter1d

from sfaloc.sfa.hierarchy import _Node, extract_patches
from sfaloc.sfa import LinearSFA, QuadraticSFA, TwoStepSFA, quadratic_expansion

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from sfaloc.sfa.mdp_compat import mdp

MIN_CORR = 0.9999


def _percol_abscorr(a, b):
    assert a.shape == b.shape
    return np.array([abs(np.corrcoef(a[:, k], b[:, k])[0, 1]) for k in range(a.shape[1])])


def _data(rng, n=1200, d=12, latent=6):
    z = gaussian_filter1d(rng.standard_normal((n, latent)), 8, axis=0)
    return z @ rng.standard_normal((latent, d)) + 0.05 * rng.standard_normal((n, d))


def test_quadratic_expansion_equals_mdp(rng):
    x = rng.standard_normal((50, 7))
    np.testing.assert_allclose(quadratic_expansion(x), mdp.nodes.QuadraticExpansionNode()(x),
                               rtol=1e-14)


def test_linear_sfa_equals_sfanode(rng):
    x = _data(rng)
    node = mdp.nodes.SFANode(output_dim=8)
    node.train(x[:700])
    node.train(x[700:])
    node.stop_training()
    m = LinearSFA(8).fit([x[:700], x[700:]])
    assert _percol_abscorr(m.transform(x), node.execute(x)).min() >= MIN_CORR
    np.testing.assert_allclose(m.delta_, node.d, rtol=1e-4)


def test_quadratic_sfa_equals_mdp_flow(rng):
    x = _data(rng, d=5, latent=4)
    flow = mdp.Flow([mdp.nodes.QuadraticExpansionNode(), mdp.nodes.SFANode(output_dim=6)])
    flow.train(x)
    m = QuadraticSFA(6).fit(x)
    assert _percol_abscorr(m.transform(x), flow(x)).min() >= MIN_CORR


def test_two_step_equals_mdp_flow(rng):
    x = _data(rng, d=30, latent=10)
    flow = mdp.Flow([mdp.nodes.SFANode(output_dim=6), mdp.nodes.QuadraticExpansionNode(),
                     mdp.nodes.SFANode(output_dim=4)])
    flow.train(x)
    m = TwoStepSFA(linear_dim=6, output_dim=4).fit(x)
    assert _percol_abscorr(m.transform(x), flow(x)).min() >= MIN_CORR


def test_hierarchical_layer_equals_mdp_hinet_layer(rng):
    """One layer: our shared node over patches == Rectangular2dSwitchboard + CloneLayer."""
    n, h, w = 600, 6, 8
    lat = gaussian_filter1d(rng.standard_normal((n, 10)), 10, axis=0)
    img = (lat @ rng.standard_normal((10, h * w))).reshape(n, h, w)
    img += 0.3 * rng.standard_normal((n, h, w))
    sw = mdp.hinet.Rectangular2dSwitchboard(in_channels_xy=(w, h), field_channels_xy=(4, 4),
                                            field_spacing_xy=(2, 2), in_channel_dim=1)
    fnode = mdp.hinet.FlowNode(mdp.Flow([
        mdp.nodes.SFANode(input_dim=sw.out_channel_dim, output_dim=5),
        mdp.nodes.QuadraticExpansionNode(), mdp.nodes.SFANode(output_dim=4)]))
    flow = mdp.Flow([sw, mdp.hinet.CloneLayer(fnode, n_nodes=sw.output_channels)])
    flow.train(img.reshape(n, -1))
    ym = flow(img.reshape(n, -1))

    v = extract_patches(img[..., None], (4, 4), (2, 2), wrap=False)  # (n, 2, 3, 4, 4, 1)
    assert v.shape[1:3] == (2, 3) == sw.out_channels_xy[::-1]
    node = _Node(hidden_dim=5, out_dim=4, noise_std=0.0, clip=None, rank_threshold=1e-10, seed=0)

    def chunks():
        for i in range(2):
            for j in range(3):
                yield v[:, i, j].reshape(n, -1)

    node.fit(chunks)
    ours = np.concatenate([node.transform(c) for c in chunks()], axis=1)  # row-major positions
    assert _percol_abscorr(ours, ym).min() >= MIN_CORR
