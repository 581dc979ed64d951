"""sfaloc: SFA-based self-localization under changing conditions.

A reproduction of Haris, Franzius & Bauer-Wersing, "Robust Outdoor Self-localization In
Changing Environments" (IROS 2019). The subpackages follow the paper's chain, each layer
importing only those below it (``tests/test_layers.py`` enforces it):

- :mod:`sfaloc.world`: scene -> conditions -> route -> renders -> panoramas -> stored dataset;
- :mod:`sfaloc.sfa`: Slow Feature Analysis, a small library that knows nothing of robots;
- :mod:`sfaloc.localization`: features -> training sequence -> SFA -> regression -> metrics;
- :mod:`sfaloc.artefact`: notebooks with a profile, figures and tables, the report, exercises.

Beside them, used by all: :mod:`sfaloc.paths`, :mod:`sfaloc.profiles`, :mod:`sfaloc.atomic`,
:mod:`sfaloc.cache`, :mod:`sfaloc.process`, :mod:`sfaloc.progress`.
"""

__version__ = "0.1.0"

# Before anything loads numpy: one numeric configuration on every machine (sfaloc.numerics).
from sfaloc.numerics import pin as _pin

_pin()
