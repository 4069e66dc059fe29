"""Robot-assisted hair grooming for empc: the Kinova Gen3 with a comb around a head model."""

__all__: list[str] = []
