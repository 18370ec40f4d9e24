"""The MAVLink 2 signing timestamp and one process's signing clock.

Spec (mavlink.io "Message Signing", "Timestamp Handling"): a timestamp counts 10 us units
since 2015-01-01 00:00 GMT in 48 bits; a sender never repeats one; a receiver's timestamp
is the larger of its own clock and the newest timestamp it accepted, and a frame more than
one minute behind it is refused (:data:`WINDOW_TICKS`, applied by
:class:`autopilot.link.signing.verifier.Verifier`).
"""

from __future__ import annotations

from collections.abc import Callable

EPOCH_UNIX_S = 1420070400
"""2015-01-01 00:00:00 GMT in Unix seconds: the signing timestamp's epoch."""
TICKS_PER_S = 100_000
"""Signing timestamp units (10 us) per second."""
_EPOCH_TICKS = EPOCH_UNIX_S * TICKS_PER_S      # the epoch in ticks of Unix time
WINDOW_TICKS = 60 * TICKS_PER_S
"""The spec's one minute (6,000,000 units): how far behind the receiver's timestamp a
signed frame may be and still be accepted."""
TIMESTAMP_MAX = (1 << 48) - 1
"""Largest 48-bit timestamp (about the year 2104)."""


def timestamp_from_unix(unix_s: float) -> int:
    """Signing timestamp (10 us units since 2015-01-01 GMT) of a Unix time in seconds;
    0 for times before 2015 (as pymavlink and MAVProxy clamp them)."""
    return max(0, int(unix_s * TICKS_PER_S) - _EPOCH_TICKS)


class SigningClock:
    """The signing timestamp of one process: the sender's next timestamp and the
    receiver's notion of now, in 10 us units since 2015-01-01 GMT.

    ``wall_time_s`` returns Unix time in seconds (``time.time`` in a process, a fake in
    tests). :meth:`next` never repeats and never goes back, even if the wall clock does;
    :meth:`observe` applies the spec's rule that a correctly signed incoming timestamp
    later than ours replaces ours. A signer and a verifier of one process share one clock.
    """

    __slots__ = ("_wall", "_last")

    def __init__(self, wall_time_s: Callable[[], float]) -> None:
        self._wall = wall_time_s
        self._last = -1           # so that a wall clock before 2015 still yields 0, 1, ...

    def now(self) -> int:
        """The local timestamp: max(wall clock, last issued or observed timestamp)."""
        wall = int(self._wall() * TICKS_PER_S) - _EPOCH_TICKS
        return wall if wall > self._last else self._last

    def next(self) -> int:
        """A timestamp for the next signed frame, larger than every earlier one (from the
        wall clock while it runs ahead, else the last one plus 1)."""
        ts = int(self._wall() * TICKS_PER_S) - _EPOCH_TICKS    # one subtraction, of ints
        last = self._last
        if ts <= last:
            ts = last + 1
        self._last = ts
        return ts

    def observe(self, timestamp: int) -> None:
        """Raise the local timestamp to ``timestamp`` if it is later (an accepted frame's)."""
        if timestamp > self._last:
            self._last = timestamp
