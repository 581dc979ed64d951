"""sfaloc: SFA-based self-localization under changing conditions.

A reproduction of Haris, Franzius & Bauer-Wersing, "Robust Outdoor Self-localization In
Changing Environments" (IROS 2019). The data flows one way, one module per step:

scene -> render -> unwrap (panoramas) -> dataset (storage) -> fourier (features)
-> reorder (training sequence) -> sfa / hierarchy (models) -> regression -> metrics.
"""

__version__ = "0.1.0"
