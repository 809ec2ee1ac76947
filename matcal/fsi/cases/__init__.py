"""FSI cases: ``turek_hron`` (benchmark validation) and ``fin`` (flapping fin)."""

__all__ = ["turek_hron", "fin"]
