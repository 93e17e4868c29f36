"""The one exception type the dynamics layer raises for bad models and values."""


class ModelError(ValueError):
    """A system, parameter or state that is not allowed; the message says why and what is."""
