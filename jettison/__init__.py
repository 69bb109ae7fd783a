"""The ``jettison`` command line and its bundled example scenarios (the interface layer)."""
