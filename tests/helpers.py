"""Test helpers."""


class PythonWrapper:
    """A user-side controller that calls a built-in one: forces the slow Python path."""

    def __init__(self, inner):
        self.inner = inner
        self.dt = inner.dt
        self.sensor = inner.sensor

    def reset(self):
        self.inner.reset()

    def step(self, t, y):
        return self.inner.step(t, y)

    def signals(self):
        return self.inner.signals()
