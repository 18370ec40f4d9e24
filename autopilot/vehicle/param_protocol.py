"""The MAVLink parameter protocol of the vehicle: PARAM_REQUEST_LIST, _READ and PARAM_SET.

Over the parameter table of :mod:`autopilot.vehicle.parameters` (names, ranges, how a
value becomes new settings) this module answers the microservice:

- PARAM_REQUEST_LIST: the whole table, at most once per :data:`PARAM_LIST_INTERVAL_S` of
  wall time; requests inside that window are answered by the list just sent (it goes to
  every peer), so a flood of requests costs one list, not one each;
- PARAM_REQUEST_READ: one PARAM_VALUE by index (param_index >= 0) or by name;
- PARAM_SET: a value outside the parameter's range, or one the settings refuse, is refused
  (PARAM_VALUE with the old value, and a STATUSTEXT saying why). A guidance parameter while
  a plan flies is checked by planning again with it (beside the loop, through
  :meth:`ParamHost.ask_replan`); it is answered when that plan is made (:meth:`replanned`),
  and set only if the plan could be made. While one such check runs, another guidance
  parameter is refused ("busy"), and a retry of the same set is not answered twice.

It also keeps what differs from the command line's values (what ``--state-dir`` stores)
and restores stored values at start.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from pymavlink.dialects.v20 import common as mav

from autopilot.vehicle.parameters import ParamTable
from autopilot.vehicle.plan_requests import ParamChange
from autopilot.vehicle.planning import PlanOutcome
from autopilot.vehicle.settings import AutopilotSettings

PARAM_LIST_INTERVAL_S = 1.0


class ParamHost(Protocol):
    """What the protocol needs of the vehicle."""

    @property
    def settings(self) -> AutopilotSettings: ...

    def commit_settings(self, new: AutopilotSettings) -> None:
        """Fly ``new`` from now on (and store what changed)."""
        ...

    def statustext(self, text: str, severity: int = mav.MAV_SEVERITY_INFO) -> None: ...

    def ask_replan(self, new: AutopilotSettings, change: ParamChange) -> bool:
        """Ask for the plan that flies made again with ``new``'s guidance limits; False
        (nothing asked) when no plan flies."""
        ...

    def handler_failed(self, where: str, exc: BaseException) -> None: ...


def _param_name(param_id) -> str:
    name = param_id if isinstance(param_id, str) else param_id.decode()
    return name.rstrip("\0")


class ParamProtocol:
    """The parameter microservice over ``table``; ``send`` sends a pymavlink message built
    with the vehicle's encoder ``mav_encoder``; ``pending`` says which guidance parameter's
    re-plan is being made (None if none)."""

    def __init__(self, table: ParamTable, host: ParamHost, mav_encoder,
                 send: Callable[[object], None],
                 pending: Callable[[], ParamChange | None]) -> None:
        self.table = table
        self.host = host
        self.mav = mav_encoder
        self.send = send
        self.pending = pending
        self.list_wall = -float("inf")      # wall time of the last full list sent
        # The command line's values: what is stored is what differs from them.
        self.base = {sp.name: table.get(host.settings, sp.name) for sp in table.specs}

    def value_msg(self, name: str) -> object:
        """PARAM_VALUE of ``name`` with its current value."""
        t = self.table
        return self.mav.param_value_encode(name.encode(), t.get(self.host.settings, name),
                                           mav.MAV_PARAM_TYPE_REAL32, len(t), t.index[name])

    def on_request_list(self, msg, wall: float) -> None:
        """PARAM_REQUEST_LIST: every PARAM_VALUE, unless a list went out less than
        :data:`PARAM_LIST_INTERVAL_S` ago."""
        if 0.0 <= wall - self.list_wall < PARAM_LIST_INTERVAL_S:
            return
        self.list_wall = wall
        for spec in self.table.specs:
            self.send(self.value_msg(spec.name))

    def on_request_read(self, msg, wall: float) -> None:
        """PARAM_REQUEST_READ by index, or by name when the index is -1; unknown: silence."""
        name = _param_name(msg.param_id)
        if msg.param_index >= 0:
            if msg.param_index < len(self.table):
                self.send(self.value_msg(self.table.specs[msg.param_index].name))
        elif name in self.table.by_name:
            self.send(self.value_msg(name))

    def on_set(self, msg, wall: float) -> None:
        """PARAM_SET (the module text says what is refused and what waits for a re-plan)."""
        host = self.host
        name = _param_name(msg.param_id)
        if name not in self.table.by_name:
            host.statustext(f"unknown parameter {name}", mav.MAV_SEVERITY_WARNING)
            return
        value = float(msg.param_value)
        settings = host.settings
        new, err = self.table.set(settings, name, value)
        waiting = self.pending()
        if err is None and waiting is not None:
            if (waiting.name, waiting.value) == (name, value):
                return                      # a retry: answered when its check is done
            if new.guidance != settings.guidance:
                err = f"{name}: busy checking {waiting.name} against the plan; set it again"
        if err is not None:
            host.statustext(f"refused {err}"[:200], mav.MAV_SEVERITY_WARNING)
        elif new.guidance != settings.guidance and host.ask_replan(new, ParamChange(name, value)):
            return
        else:
            host.commit_settings(new)
        self.send(self.value_msg(name))

    def replanned(self, change: ParamChange, mode_name: str, outcome: PlanOutcome,
                  then: Callable[[], None]) -> None:
        """The re-plan checking ``change`` (made in mode ``mode_name``) is finished: set
        the parameter (and call ``then``, which installs the plan) or refuse it, then
        answer with its PARAM_VALUE."""
        host = self.host
        new, err = self.table.set(host.settings, change.name, change.value)
        if err is None and outcome.error is not None:
            if not isinstance(outcome.error, ValueError):
                host.handler_failed(f"{change.name} re-plan", outcome.error)
            err = (f"{change.name} {change.value:g}: the {mode_name} plan cannot be "
                   f"flown with it: {outcome.error}")
        if err is not None:
            host.statustext(f"refused {err}"[:200], mav.MAV_SEVERITY_WARNING)
        else:
            host.commit_settings(new)
            then()
        self.send(self.value_msg(change.name))

    def changed(self) -> dict[str, float]:
        """The parameters whose values differ from the command line's (what is stored)."""
        settings = self.host.settings
        return {sp.name: v for sp in self.table.specs
                if (v := self.table.get(settings, sp.name)) != self.base[sp.name]}

    def restored(self, values: dict[str, float]) -> tuple[AutopilotSettings | None, list[str]]:
        """The settings with stored parameter ``values`` set, all or none: (settings, [])
        or (None, why each one that could not be set was refused: unknown, out of range,
        invalid together with the others). Values are applied in table order, again while
        that sets more of them (one may be valid only after another, e.g. a speed range
        and the cruise speed)."""
        todo = dict(values)
        problems: dict[str, str] = {}
        settings = self.host.settings
        progress = True
        while todo and progress:
            progress = False
            for spec in self.table.specs:
                if spec.name not in todo:
                    continue
                new, err = self.table.set(settings, spec.name, float(todo[spec.name]))
                if err is None:
                    settings = new
                    del todo[spec.name]
                    problems.pop(spec.name, None)
                    progress = True
                else:
                    problems[spec.name] = err
        for name in todo:
            if name not in self.table.by_name:
                problems[name] = f"{name}: no such parameter"
        if todo:
            return None, [problems[name] for name in todo]
        return settings, []


__all__ = ["PARAM_LIST_INTERVAL_S", "ParamHost", "ParamProtocol"]
