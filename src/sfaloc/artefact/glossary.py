"""What the method names in the tables and figures mean, once, in words (the report and its PDF
show this legend; the names themselves are those of :data:`sfaloc.localization.experiment.METHODS`
and of the readouts, :data:`sfaloc.localization.readout.READOUTS`)."""
from __future__ import annotations

#: A model or baseline: its name in the tables -> what it is.
METHODS = {
    "fourier-position": "the paper's fast model: row-wise Fourier magnitudes of the panorama, two-step SFA "
                        "(linear, then quadratic), trained on the recordings joined by position; read out by "
                        "the paper's linear regression",
    "fourier-concatenated": "the same model trained on the recordings one after another (not joined): the "
                            "paper's comparison",
    "fourier-shuffled": "the same model trained on the images in random order: a control with no slowness to find",
    "hierarchical-position": "the paper's raw-image model: a 4-layer hierarchical SFA network on the grey "
                             "panoramas, joined by position",
    "hierarchical-concatenated": "the hierarchical network trained on the recordings one after another",
    "nn-fourier": "a baseline with no learning: the position of the training view nearest in Fourier features "
                  "(the raw map)",
    "nn-fourier-selected": "the same map with its neighbours and a brightness normalisation chosen on the "
                           "training conditions",
    "nn-hog-selected": "the same selected map on a descriptor with no learned weights: histograms of gradient "
                       "orientations in horizontal bands of the panorama (its number of bands chosen too)",
    "pca-fourier": "PCA of the Fourier features to as many outputs as SFA has, with the same readout: is "
                   "slowness needed?",
}
#: A readout after ``+`` (ours, beyond the paper): its name -> what it is.
READOUTS = {
    "codebook": "prototypes in the model's output space, each labelled with the mean place of its training "
                "views; the answer is the inverse-distance mean of the nearest prototypes' places",
    "knn": "the mean place of the nearest training outputs (stores every training output)",
    "rbf": "radial basis functions on the outputs, then ridge regression",
    "quadratic": "ridge regression on the outputs and their products",
}


def legend_rows() -> list[tuple[str, str]]:
    """``(name, meaning)`` for every method, then every readout suffix (``+codebook``)."""
    return list(METHODS.items()) + [(f"<method>+{k}", v) for k, v in READOUTS.items()]
