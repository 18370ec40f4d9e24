"""The sim's sensors and its ground truth on the wire (only with sensor errors on).

With exact sensors the sim emits its state as it always has (LOCAL_POSITION_NED + ATTITUDE
of system 250, component 191: then measurement and truth are one). With sensor errors on,
per step and in this order, each its own datagram:

1. the sensor samples due at this step (:class:`sim.truth.SensorSuite`, each at its own
   rate, time-stamped with its time of validity): the DVL as ODOMETRY from component 197,
   the AHRS as ATTITUDE from component 200, the position fixes arriving now as
   GLOBAL_VISION_POSITION_ESTIMATE from component 158, the fields of
   :mod:`autopilot.link.sensors` (none due: no datagram);
2. the state as measured (component 191, as before: each channel held at its latest sample,
   :class:`sim.truth.SensorModel`), which a vehicle flying ``--navigation direct`` flies on
   and which is every vehicle's clock (its ``time_boot_ms``);
3. the ground truth, LOCAL_POSITION_NED + ATTITUDE of the true state from component 192
   (:data:`autopilot.link.ids.TRUTH_COMPID`), same layout as 2, for loggers and analysis:
   the vehicle drops it unread.

The sensors come first so a vehicle has every sample of step k before the state that makes
it run step k. Everything is computed once per step (:meth:`SensorLink.frames` caches by
step) so a state the sim re-sends (the lockstep hold) carries the same samples and the run
stays the same run.
"""

from __future__ import annotations

import math

from autopilot.link import fastcodec, ids, sensors
from autopilot.link.signing.signer import Signer
from sim.truth import SensorModel, SensorParams, SensorSuite


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class _Component:
    """One component of the sim's system, with its own sequence number: frames of
    :data:`autopilot.link.fastcodec.SENSOR_MESSAGES` (the bytes pymavlink packs)."""

    def __init__(self, compid: int) -> None:
        self.compid = compid
        self.seq = 0

    def pack(self, cls, fields: dict) -> bytes:
        data = fastcodec.encode_sensor(cls, self.seq, ids.SIM_SYSID, self.compid, fields)
        self.seq = (self.seq + 1) % 256
        return data


class SensorLink:
    """The datagrams of one step with sensor errors on (module text); ``depth_m`` is the
    depth reported with every position (m)."""

    def __init__(self, params: SensorParams, depth_m: float) -> None:
        self.model = SensorModel(params)       # the state as measured (component 191)
        self.suite = SensorSuite(params)       # the samples (same seed: the same draws)
        self.depth_m = depth_m
        self._dvl = _Component(sensors.DVL_COMPID)
        self._ahrs = _Component(sensors.AHRS_COMPID)
        self._fix = _Component(sensors.FIX_COMPID)
        self._truth_seq = 0
        self._k: int | None = None
        self._cached: tuple[tuple[float, ...], bytes] = ((), b"")
        self.samples = 0
        """Sensor messages emitted so far (each counted once, not per re-send)."""

    def frames(self, k: int, t: float, x: tuple[float, ...]) -> tuple[tuple[float, ...], bytes]:
        """The measured state ``(x, y, psi, u, v, r)`` of step ``k`` at sim time ``t`` (s)
        of the truth ``x``, and the datagram of the sensor samples due then (b"" if none),
        computed at the first call for ``k`` and repeated after."""
        if k == self._k:
            return self._cached
        meas = self.model.measure(t, x)
        dvl, ahrs, fixes = self.suite.measure(t, x)
        out = []
        if dvl is not None:
            out.append(self._dvl.pack(fastcodec.ODO, sensors.encode_dvl(dvl)))
        if ahrs is not None:
            out.append(self._ahrs.pack(fastcodec.ATT, sensors.encode_ahrs(ahrs)))
        for fix in fixes:
            out.append(self._fix.pack(fastcodec.GVPE, sensors.encode_fix(fix)))
        self.samples += len(out)
        self._k = k
        self._cached = (meas, b"".join(out))
        return self._cached

    def truth(self, tms: int, x: tuple[float, ...], signer: Signer | None) -> bytes:
        """The truth datagram (component 192) of the state ``x`` at ``tms`` ms of sim time:
        LOCAL_POSITION_NED (true position, NED velocity over ground) + ATTITUDE (true
        heading wrapped, yaw rate)."""
        psi, u, v = x[2], x[3], x[4]
        c, s = math.cos(psi), math.sin(psi)
        buf = fastcodec.encode_state(self._truth_seq, ids.SIM_SYSID, ids.TRUTH_COMPID, tms,
                                     x[0], x[1], self.depth_m, u * c - v * s, u * s + v * c,
                                     _wrap(psi), x[5], signer)
        self._truth_seq = (self._truth_seq + 2) % 256
        return buf


__all__ = ["SensorLink"]
