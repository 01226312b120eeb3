"""The compiled closed-loop engine, :func:`~furutalab.sim.simulate.simulate` and the metrics of a run."""
