"""The one exception type the dynamics layer raises for bad models and values."""


class ModelError(ValueError):
    """A system, parameter or state that is not allowed; the message says why and what is.

    Raised by every builder (:func:`catalog_model`, :class:`EPSSystem`, ...) and by
    the integration when a state leaves the floats; a ``ValueError``, so code that
    already catches those keeps working.
    """
