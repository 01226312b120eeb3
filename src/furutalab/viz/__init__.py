"""Figures and animations (matplotlib ``Figure`` objects: no backend is switched)."""
