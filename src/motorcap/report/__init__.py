"""Reports: text, JSON and (later) figures that only read computed results."""
