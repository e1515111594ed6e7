"""Monte-Carlo sweeps of model errors."""
