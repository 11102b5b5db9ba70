"""Tools for developers of labyrinth (not part of the installed library)."""
