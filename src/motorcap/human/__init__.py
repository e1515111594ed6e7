"""The human side: Fitts' law data sets."""
