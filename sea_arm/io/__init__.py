"""Results on disk and on screen: atomic files and staged folders, flattened tables, figure
helpers."""

__all__ = []
