"""Errors that end a run; str() is the one-line message for the user."""


class SimulationError(RuntimeError):
    """The run cannot go on (it diverged, or the adaptive step collapsed)."""
