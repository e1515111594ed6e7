"""Trials: one tidy table per study, whatever produced the errors (see :mod:`.schema`)."""
