"""Inches and metres at the edges; SI inside."""

from __future__ import annotations

INCH = 0.0254  # m, exactly
