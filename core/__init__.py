"""The vectorised CFE physics core: numpy only, batch-first arrays."""
