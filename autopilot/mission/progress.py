"""Mission progress from the vehicle's position: which item is current, when each is reached.

Pure and deterministic (no clock, no I/O): the caller passes the time and the position, for
example every control step of the SITL autopilot, and sends MISSION_ITEM_REACHED for each
:class:`ItemReached` returned and MISSION_CURRENT for :attr:`ProgressState.current`.

Rules, in item order (an item is only tested once every item before it is complete):

- speed change: complete as soon as it becomes current (no MISSION_ITEM_REACHED: it is not a
  place);
- waypoint: reached and complete when the distance to it is <= its acceptance radius; a
  waypoint within its radius of the start is reached at the first update;
- loiter: reached when the vehicle is within ``loiter_acceptance_m`` of the circle
  (``|distance to centre - radius| <=``); complete after ``turns`` turns about the centre
  in the loiter direction counted from there (the angle swept, unwrapped), or ``time_s``
  seconds after it was reached; an unlimited loiter never completes.

No item is skipped: a waypoint that is missed stays current (the guidance passes through
each waypoint exactly, so a vehicle that tracks its reference reaches it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from autopilot.mission.model import DEFAULT_ACCEPTANCE_RADIUS_M, Loiter, Mission, Waypoint

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class ItemReached:
    """Item ``seq`` was reached at time ``t_s`` (s): send MISSION_ITEM_REACHED(seq)."""

    seq: int
    t_s: float


@dataclass(frozen=True)
class ProgressState:
    """Where the mission stands.

    current : int or None
        Seq of the item being flown; None once every item is complete.
    loiter_since_s : float or None
        When the current loiter was reached (None: not yet, or not a loiter).
    swept_rad : float
        Angle swept about the current loiter's centre since it was reached, counted in
        its direction (rad).
    last_bearing_rad : float or None
        Bearing of the vehicle from the loiter centre at the previous update.
    reached, completed : tuple of (seq, t_s)
        Every arrival and every completion so far, in order.
    """

    current: int | None
    loiter_since_s: float | None = None
    swept_rad: float = 0.0
    last_bearing_rad: float | None = None
    reached: tuple[tuple[int, float], ...] = ()
    completed: tuple[tuple[int, float], ...] = ()


def start_progress(mission: Mission, first_item: int = 0) -> ProgressState:
    """The state before the first update, with item ``first_item`` current."""
    if not 0 <= first_item <= len(mission.items):
        raise ValueError(f"first_item: expected 0..{len(mission.items)}, got {first_item!r}")
    return ProgressState(first_item if first_item < len(mission.items) else None)


def _complete(state: ProgressState, n_items: int, t: float) -> ProgressState:
    seq = state.current
    assert seq is not None
    nxt = seq + 1 if seq + 1 < n_items else None
    return ProgressState(nxt, None, 0.0, None, state.reached, state.completed + ((seq, t),))


def advance(mission: Mission, state: ProgressState, t_s: float, north_m: float,
            east_m: float, loiter_acceptance_m: float = DEFAULT_ACCEPTANCE_RADIUS_M
            ) -> tuple[ProgressState, tuple[ItemReached, ...]]:
    """One update at time ``t_s`` (s) with the vehicle at (``north_m``, ``east_m``).

    Returns the new state and the items reached during this update (possibly several, e.g.
    consecutive waypoints within their radius of the start).
    """
    events: list[ItemReached] = []
    items = mission.items
    while (index := state.current) is not None:
        item = items[index]
        if isinstance(item, Waypoint):
            if math.hypot(north_m - item.north_m, east_m - item.east_m) \
                    > item.acceptance_radius_m:
                break
            events.append(ItemReached(index, t_s))
            state = replace(state, reached=state.reached + ((index, t_s),))
            state = _complete(state, len(items), t_s)
        elif isinstance(item, Loiter):
            dn, de = north_m - item.north_m, east_m - item.east_m
            bearing = math.atan2(de, dn)
            if state.loiter_since_s is None:
                if abs(math.hypot(dn, de) - item.radius_m) > loiter_acceptance_m:
                    break
                events.append(ItemReached(index, t_s))
                state = replace(state, loiter_since_s=t_s, swept_rad=0.0,
                                last_bearing_rad=bearing,
                                reached=state.reached + ((index, t_s),))
            else:
                assert state.last_bearing_rad is not None
                step = (bearing - state.last_bearing_rad + math.pi) % TWO_PI - math.pi
                state = replace(state, swept_rad=state.swept_rad + item.direction * step,
                                last_bearing_rad=bearing)
            assert state.loiter_since_s is not None  # set on arrival just above or before
            done = (item.turns is not None and state.swept_rad >= TWO_PI * item.turns) or \
                (item.time_s is not None and t_s - state.loiter_since_s >= item.time_s)
            if not done:
                break
            state = _complete(state, len(items), t_s)
        else:
            state = _complete(state, len(items), t_s)
    return state, tuple(events)


class MissionProgress:
    """Convenience holder of a :class:`ProgressState` for a loop that updates it in place.

    ``update(t, north, east)`` returns the items reached; ``current``, ``finished``,
    ``reached_times`` (seq -> first arrival time) read the state.
    """

    def __init__(self, mission: Mission, first_item: int = 0,
                 loiter_acceptance_m: float = DEFAULT_ACCEPTANCE_RADIUS_M) -> None:
        if not loiter_acceptance_m > 0:
            raise ValueError(f"loiter_acceptance_m: expected > 0, got {loiter_acceptance_m!r}")
        self.mission = mission
        self.loiter_acceptance_m = loiter_acceptance_m
        self.state = start_progress(mission, first_item)

    def update(self, t_s: float, north_m: float, east_m: float) -> tuple[ItemReached, ...]:
        self.state, events = advance(self.mission, self.state, t_s, north_m, east_m,
                                     self.loiter_acceptance_m)
        return events

    @property
    def current(self) -> int | None:
        return self.state.current

    @property
    def finished(self) -> bool:
        return self.state.current is None

    @property
    def reached_times(self) -> dict[int, float]:
        return dict(self.state.reached)

    @property
    def completed_times(self) -> dict[int, float]:
        return dict(self.state.completed)


__all__ = ["ItemReached", "MissionProgress", "ProgressState", "advance", "start_progress"]
