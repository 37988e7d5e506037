"""Input errors that name the offending key, its value and what is allowed."""


class InputError(ValueError):
    """Bad user input: the message names the parameter, its value and the allowed range."""

    def __init__(self, key, value, allowed):
        self.key, self.value, self.allowed = key, value, allowed
        super().__init__(f"invalid {key} = {value!r}: allowed {allowed}")


def check_range(key, value, lo=None, hi=None, lo_open=False, hi_open=False):
    """Return ``float(value)`` if it lies in the interval, else raise InputError naming ``key``."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(key, value, "a real number") from None
    lo_txt = "(-inf" if lo is None else ("(" if lo_open else "[") + f"{lo:g}"
    hi_txt = "inf)" if hi is None else f"{hi:g}" + (")" if hi_open else "]")
    bad = x != x  # NaN
    if lo is not None:
        bad |= x <= lo if lo_open else x < lo
    if hi is not None:
        bad |= x >= hi if hi_open else x > hi
    if bad:
        raise InputError(key, value, f"{lo_txt}, {hi_txt}")
    return x


def lookup(registry, key, name):
    """registry[name], or an InputError naming ``key``, the value and the registered names."""
    if name not in registry:
        raise InputError(key, name, "one of " + ", ".join(registry))
    return registry[name]
