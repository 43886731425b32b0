"""Work-arounds for known fmpy 0.3.32 limitations, shared by the main job and the tests."""

import contextlib

import fmpy.simulation


@contextlib.contextmanager
def input_derivatives_fix():
    """fmpy 0.3.32's `Input` allocates 9 derivative slots per input type
    (`derivatives=(value_type * 9)()` in simulation.py), so
    `set_input_derivatives=True` fails with more than 9 continuous inputs
    ("ValueError: Can only assign sequence of same size"); the tentacle has
    48. This resizes the buffer to the number of inputs while it is active."""
    original = fmpy.simulation.Input.__init__

    def init(self, *args, **kwargs):
        original(self, *args, **kwargs)
        self.continuous = [c._replace(derivatives=(type(c.values)._type_ * len(c.values))()) for c in self.continuous]

    fmpy.simulation.Input.__init__ = init
    try:
        yield
    finally:
        fmpy.simulation.Input.__init__ = original
