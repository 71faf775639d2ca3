"""The reference backend (``--backend reference``): exhaustive and exact, for small problems and tests."""
