"""The library's front door: the arguments of its public functions, checked before any work.

A bad argument is a :class:`ModelError` (a ``ValueError``) that names the argument,
says what is allowed and repeats what was given; it never surfaces as a numpy
error deep inside, a silent NaN, or a call that runs until memory is gone.  The
ranges are those of the nodes' parameters where there is one (``angle_tolerance``,
``dwell_time``); a run's size is bounded by what the machine can hold.
"""

from __future__ import annotations

import math
import numbers

from .errors import ModelError

#: Most integration steps one call takes: ~1 hour at the fastest step (~3 us).
MAX_STEPS = 10 ** 9
#: Share of the available memory a result may take.
MEMORY_SHARE = 0.5


def shown(value, limit=60):
    """Return repr(value), cut to ``limit`` characters (a user's value may be anything)."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


def limit(x):
    """Return a range limit as people write it: 0.1, 100, 1e6."""
    return f"{x:.0e}".replace("e+0", "e").replace("e+", "e") if abs(x) >= 1e5 else f"{x:g}"


def real(name, value, low=None, high=None, low_open=False, numbers_only=True):
    """Return ``value`` as a finite float in [low, high] ((low, high] if ``low_open``).

    The one range check of a number, for the library's arguments and the parameters
    (``catalog.check_scalar``).  ``numbers_only``: a string such as '0.5' is refused
    (a parameter's value from YAML may be one and is converted).
    """
    if numbers_only and (isinstance(value, bool) or not isinstance(value, numbers.Real)):
        raise ModelError(f"{name} must be a number; got {shown(value)}")
    integral = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    try:
        x = float(value)
    except OverflowError:           # an integer beyond any float: out of every range
        x = math.inf if value > 0 else -math.inf
    except (TypeError, ValueError):
        raise ModelError(f"{name} must be a number; got {shown(value)}") from None
    # an integer is compared as one: float(2**63 - 1) rounds up past the top of a range
    v = int(value) if integral else x
    below = low is not None and (v <= low if low_open else v < low)
    if not (integral or math.isfinite(x)) or below or (high is not None and v > high):
        if low is not None and high is not None:
            allowed = f"in {'(' if low_open else '['}{limit(low)}, {limit(high)}]"
        elif low is not None:
            allowed = f"finite and {'>' if low_open else '>='} {limit(low)}"
        else:
            allowed = "finite"
        # the value as given: 0.1000001 must not read "got 0.1"
        raise ModelError(f"{name} must be {allowed}; got {shown(value)}")
    return x


def vector(system, values, what):
    """Return ``values`` as a float array of the system's n values, or raise ModelError."""
    import numpy as np
    try:
        v = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ModelError(f"{what} must be a list of {system.n} numbers") from None
    if v.size != system.n:
        raise ModelError(f"{what} must have n = {system.n} values ({', '.join(system.labels)}); "
                         f"got {v.size}")
    return v


def whole(name, value, low=None, high=None):
    """Return ``value`` as an int in [low, high]; a float only when it is a whole number."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ModelError(f"{name} must be a whole number; got {shown(value)}")
    if isinstance(value, numbers.Integral):
        k = int(value)              # as an integer: 2**63 - 1 is whole, 10**30 too
    elif math.isfinite(float(value)) and float(value).is_integer():
        k = int(value)
    else:
        raise ModelError(f"{name} must be a whole number; got {shown(value)}")
    if (low is not None and k < low) or (high is not None and k > high):
        allowed = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ModelError(f"{name} must be {allowed}; got {shown(value)}")
    return k


def grid(duration, dt, every):
    """Return (steps, every) of a fixed-step run of ``duration`` s, or raise ModelError."""
    duration = real("duration", duration, 0.0)
    dt = real("dt", dt, 0.0, low_open=True)
    every = whole("every", every, 1)
    steps = duration / dt
    if steps > MAX_STEPS:
        raise ModelError(f"duration / dt = {steps:.3g} steps; one call takes at most "
                         f"{MAX_STEPS:.0e}: raise dt or shorten duration")
    steps = int(round(steps))
    if steps == 0 and duration > 0.0:
        raise ModelError(f"dt = {dt!r} s is longer than twice duration = {duration!r} s: not "
                         "one step fits; lower dt")
    return steps, every


def available_memory():
    """Return the memory this process may still take [bytes], or None if unknown.

    The machine's MemAvailable, and below it the room left under the process's own
    address-space limit (RLIMIT_AS: a container's or ``ulimit -v``), whichever is less.
    """
    found = []
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    found.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        pass
    try:
        import resource
        limit = resource.getrlimit(resource.RLIMIT_AS)[0]
        if limit != resource.RLIM_INFINITY:
            with open("/proc/self/statm", encoding="ascii") as fh:
                used = int(fh.read().split()[0]) * resource.getpagesize()
            found.append(max(limit - used, 0))
    except (ImportError, OSError, ValueError, IndexError):
        pass
    return min(found) if found else None


def fits(samples, sample_bytes, what):
    """Raise ModelError unless ``samples`` samples of ``sample_bytes`` fit in memory."""
    memory = available_memory()
    if memory is None:
        return
    need, room = samples * sample_bytes, MEMORY_SHARE * memory
    if need > room:
        raise ModelError(
            f"{what} would keep {samples:.3g} samples (~{need / 2 ** 30:.3g} GB); "
            f"{int(room // sample_bytes):.3g} fit in half the {memory / 2 ** 30:.3g} GB "
            "available: raise every or dt, or shorten duration")


def instance(name, value, kind, hint):
    """Raise ModelError unless ``value`` is a ``kind``; ``hint`` says where one comes from."""
    if not isinstance(value, kind):
        kinds = " or ".join(k.__name__ for k in (kind if isinstance(kind, tuple) else (kind,)))
        raise ModelError(f"{name} must be {_a(kinds)} {kinds} ({hint}); got "
                         f"{_a(type(value).__name__)} {type(value).__name__}")


def _a(word):
    return "an" if word[:1].lower() in "aeiou" else "a"
