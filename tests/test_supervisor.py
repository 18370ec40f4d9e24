"""The law supervisor alone: fallback on a failure, resume after recover_s of OK, policy stop.

A scripted law gives the statuses; the real Controller checks the integral restart.
Times are multiples of 0.25 s so that every comparison with recover_s is exact.
"""

import pytest

from autopilot.control.controller import Controller
from autopilot.control.fallback import FallbackGains, fallback_step
from autopilot.control.gains import default_config
from autopilot.control.laws import LawOutput, LawStatus
from autopilot.control.reference import RefSample
from autopilot.control.supervisor import (
    FallbackEntered,
    LawResumed,
    LawStopped,
    LawSupervisor,
    Source,
    SupervisorSettings,
)
from autopilot.guidance.analytic import paper_reference
from autopilot.model import load_vehicle
from autopilot.validation import ParameterError

V = load_vehicle("remus100-paper")
OK, UD = LawStatus.OK, LawStatus.UD_NONPOSITIVE
X = (1.0, 2.0, 0.3, 0.8, 0.05, 0.01)
REF = RefSample(3.0, 4.0, 0.5, 0.25, 0.0, 0.0, 0.0, 0.0)


class ScriptedLaw:
    """A law whose status at step k is ``statuses[k]``; OK steps command (10, 1)."""

    def __init__(self, statuses, dt=0.25):
        self.statuses = list(statuses)
        self.dt = dt
        self.k = 0
        self.resets = 0

    def update(self, t, state):
        status = self.statuses[min(self.k, len(self.statuses) - 1)]
        self.k += 1
        tau = (10.0, 1.0) if status is OK else (0.0, 0.0)
        return (LawOutput(*tau, 0.1, 0.2, 0.0, 0.0, 0.5, 0.0, 0.0, status,
                          "" if status is OK else "ud <= 0"), REF)

    def reset(self, eu_int=None):
        self.resets += 1


def run(statuses, policy="fallback", recover_s=1.0):
    law = ScriptedLaw(statuses)
    sup = LawSupervisor(SupervisorSettings(policy, recover_s), V)
    steps = [sup.step(law, k * law.dt, X) for k in range(len(statuses))]
    return sup, law, steps


FALLBACK_TAU = fallback_step(FallbackGains(), V, REF, X)


def test_ok_law_flies_itself():
    sup, law, steps = run([OK] * 6)
    assert all(s.source is Source.LAW and (s.tau_u, s.tau_r) == (10.0, 1.0) for s in steps)
    assert all(s.event is None for s in steps) and not sup.in_fallback
    assert law.resets == 0


def test_failure_enters_fallback_with_time_status_and_reason():
    sup, law, steps = run([OK, OK, UD, UD])
    assert steps[2].event == FallbackEntered(0.5, UD, "ud <= 0")
    assert steps[3].event is None               # entered once
    for s in steps[2:]:
        assert s.source is Source.FALLBACK
        assert (s.tau_u, s.tau_r) == FALLBACK_TAU
    assert FALLBACK_TAU != (0.0, 0.0)           # the fallback steers (it is not a stop)
    assert sup.in_fallback


def test_resume_after_recover_s_of_ok_resets_the_integral():
    # fails at 0.25, OK from 0.5: OK for 1.0 s at t = 1.5
    sup, law, steps = run([OK, UD, OK, OK, OK, OK, OK, OK], recover_s=1.0)
    sources = [s.source for s in steps]
    assert sources == [Source.LAW] + [Source.FALLBACK] * 5 + [Source.LAW] * 2
    assert steps[6].event == LawResumed(1.5, 1.25)
    assert law.resets == 1 and not sup.in_fallback
    assert [type(s.event) for s in steps if s.event] == [FallbackEntered, LawResumed]


def test_no_resume_while_failing_now_and_then():
    # never OK for a whole second: stays in fallback, one event only
    pattern = [UD, OK, OK, OK, UD, OK, OK, OK, UD, OK, OK, OK, UD]
    sup, law, steps = run(pattern, recover_s=1.0)
    assert all(s.source is Source.FALLBACK for s in steps)
    assert [s.event for s in steps if s.event] == [FallbackEntered(0.0, UD, "ud <= 0")]
    assert law.resets == 0 and sup.in_fallback


def test_ok_time_counts_from_the_last_failure():
    sup, law, steps = run([UD, OK, OK, UD, OK, OK, OK, OK, OK], recover_s=1.0)
    resumed = [s.event for s in steps if isinstance(s.event, LawResumed)]
    assert resumed == [LawResumed(2.0, 2.0)]    # last failure 0.75, OK from 1.0, +1.0 s


def test_policy_stop_ends_at_the_first_failure():
    sup, law, steps = run([OK, OK, UD, OK, OK], policy="stop")
    assert steps[1].source is Source.LAW
    assert steps[2].event == LawStopped(0.5, UD, "ud <= 0")
    assert all(s.source is Source.STOPPED and (s.tau_u, s.tau_r) == (0.0, 0.0)
               for s in steps[2:])
    assert all(s.event is None for s in steps[3:])
    assert sup.stopped and not sup.in_fallback
    sup.restart()                               # a new plan flies again
    assert not sup.stopped


def test_restart_and_configure():
    law = ScriptedLaw([UD, OK, OK, OK])
    sup = LawSupervisor(SupervisorSettings(recover_s=1.0), V)
    sup.step(law, 0.0, X)
    assert sup.in_fallback
    sup.configure(SupervisorSettings(recover_s=0.25))    # taken at the next step, kept state
    assert sup.in_fallback
    assert sup.step(law, 0.25, X).source is Source.FALLBACK     # OK since 0.25: 0 s
    assert isinstance(sup.step(law, 0.5, X).event, LawResumed)  # 0.25 s of OK
    sup2 = LawSupervisor(SupervisorSettings(), V)
    sup2.step(ScriptedLaw([UD]), 0.0, X)
    sup2.restart()
    assert not sup2.in_fallback
    assert sup2.step(ScriptedLaw([OK]), 0.25, X).source is Source.LAW


def test_settings_are_validated():
    with pytest.raises(ParameterError, match="policy"):
        SupervisorSettings("continue")
    with pytest.raises(ParameterError, match="recover_s"):
        SupervisorSettings(recover_s=0.0)


def test_real_controller_integral_restarts_at_resume():
    """The paper's line with TSMC: 3 s on the reference (the integral moves), 0.5 s ahead of
    it (ud < 0: fallback), then on it again until the law resumes."""
    cfg = default_config("tsmc")
    ref = paper_reference("line")
    ctl = Controller(cfg, V, ref, 200.0)
    sup = LawSupervisor(SupervisorSettings(recover_s=0.5), V)
    on_ref = [(r.xd, r.yd, 0.4636, 0.3, 0.0, 0.0) for r in
              (ref.sample(k / 200) for k in range(2000))]     # 0.4636 rad: the line's heading
    ahead = (30.0, 15.0, 0.4636, 0.3, 0.0, 0.0)          # far ahead: the reference is behind
    events = []
    for k in range(2000):
        t = k / 200
        x = ahead if 600 <= k < 700 else on_ref[k]
        eu_before = ctl.eu_int
        step = sup.step(ctl, t, x)
        if step.event is not None:
            events.append((step.event, eu_before, ctl.eu_int))
    kinds = [type(e) for e, _, _ in events]
    assert kinds == [FallbackEntered, LawResumed], events
    entered, resumed = events[0][0], events[1][0]
    assert entered.t_s == pytest.approx(3.0) and entered.status is UD
    assert resumed.t_s == pytest.approx(3.5 + 0.5)       # OK from 3.5 s, for recover_s
    _, eu_before, eu_after = events[1]
    assert eu_before != cfg.eu_int0 and eu_after == cfg.eu_int0


def test_recovery_timer_restarts_when_time_goes_back():
    """In the fallback since t = 10.25 s, OK again from 10.5 s; the clock restarts at 0
    (a sim restart): the law takes over after recover_s of the *new* time, at 1.0 s, not
    once the old time is reached again."""
    law = ScriptedLaw([OK] * 41 + [UD] + [OK] * 100)
    sup = LawSupervisor(SupervisorSettings("fallback", 1.0), V)
    for k in range(43):                     # to t = 10.5 s: UD at 10.25, OK at 10.5
        sup.step(law, k * 0.25, X)
    assert sup.in_fallback
    steps = [sup.step(law, k * 0.25, X) for k in range(8)]    # new time 0 .. 1.75 s
    resumed = [k * 0.25 for k, s in enumerate(steps) if isinstance(s.event, LawResumed)]
    assert resumed == [1.0]
    assert steps[4].event.fallback_s == pytest.approx(1.0)
