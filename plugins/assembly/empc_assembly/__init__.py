"""Assembly domain for empc: pick, align, insert, fasten and verify parts on a fixture."""

__all__: list[str] = []
