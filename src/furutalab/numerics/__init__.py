"""The base layer of compiled numerics, below the physics: vectorisable sine/cosine and the logarithm of the
noise transform (:mod:`furutalab.numerics.trig`). It imports nothing of furutalab but the compilation settings
(:mod:`furutalab._jit`), so :mod:`furutalab.plant` and everything above may use it (docs/simulation.md)."""
