"""Pure hazard models on numpy arrays: collapse and blockades, fire, injury."""
