"""The logger's clock: sim time taken from the time fields of trusted sources (see package)."""

from __future__ import annotations

REGRESSION_TOLERANCE_NS = 1_000_000_000
"""A trusted time this far below the clock counts as a regression (sim restart)."""


class SimClock:
    """Monotonic sim time in ns from the time fields of messages of ``sources``.

    Parameters
    ----------
    sources : iterable of (int, int)
        (sysid, compid) of the programs whose time fields are sim time.

    Attributes
    ----------
    now_ns : int
        The clock: the largest trusted time seen so far, 0 before the first.
    regressions : int
        Trusted times more than :data:`REGRESSION_TOLERANCE_NS` below the clock.
    """

    def __init__(self, sources) -> None:
        self.sources = frozenset(tuple(s) for s in sources)
        self.now_ns = 0
        self.regressions = 0

    def trusts(self, sysid: int, compid: int) -> bool:
        """Whether time fields of ``(sysid, compid)`` advance the clock."""
        return (sysid, compid) in self.sources

    def observe(self, t_ns: int) -> int:
        """Take a trusted time field (ns) into account; return the clock."""
        if t_ns > self.now_ns:
            self.now_ns = t_ns
        elif t_ns < self.now_ns - REGRESSION_TOLERANCE_NS:
            self.regressions += 1
        return self.now_ns
