"""Automatic design for any rig (docs/tuning.md): a robust objective through the batch engine, differential
evolution, and design files that the other commands load. Above :mod:`furutalab.sim` in the layering."""
