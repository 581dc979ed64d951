"""The methods as objects (sfaloc.localization.methods): each declared once, a row name read once."""
import pytest

from sfaloc.localization.experiment import METHODS, READOUT_METHODS, method_and_readout
from sfaloc.localization.methods import Method, method_of


def test_every_method_is_declared_with_what_it_trains_reads_and_orders():
    assert METHODS == tuple(method_of(n).name for n in METHODS)
    hog = method_of("nn-hog-selected")
    assert (hog.family, hog.inputs, hog.selects, hog.is_map, hog.is_sfa) == ("nn", "hog", True, True, False)
    net = method_of("hierarchical-position")
    assert (net.family, net.inputs, net.ordering, net.takes_readouts, net.is_paper_model) == \
        ("hierarchical", "raw", "position", True, True)
    assert method_of("fourier-shuffled").ordering == "shuffled" and not method_of("nn-fourier").selects
    assert READOUT_METHODS == ("fourier-position", "hierarchical-position")


def test_a_row_with_another_readout_is_its_method_with_that_readout():
    m = method_of("fourier-position+codebook")
    assert (m.name, m.base, m.readout, m.family, m.is_paper_model) == \
        ("fourier-position+codebook", "fourier-position", "codebook", "fourier", False)
    assert method_and_readout("fourier-position+codebook") == ("fourier-position", "codebook")


@pytest.mark.parametrize("name, match", [
    ("bogus", "unknown method 'bogus'; methods: fourier-position"),
    ("nn-fourier+codebook", "another readout is for fourier-position, hierarchical-position"),
    ("fourier-position+magic", "readouts are linear"),
])
def test_a_name_that_is_no_method_says_what_is(name, match):
    with pytest.raises(ValueError, match=match):
        method_of(name)


def test_a_method_of_an_unknown_family_is_refused():
    with pytest.raises(ValueError, match="family must be one of fourier, hierarchical, pca, nn"):
        Method("x", "svm", "fourier")
