"""MCAP telemetry logging of the SITL MAVLink network (``auv-gcs log`` / ``auv-gcs recover``).

Modules: :mod:`~gcs_tools.mcaplog.clock` (log time = sim time), :mod:`~.logger` (datagrams ->
MCAP, crash-safe flushing, the UDP loop), :mod:`~.recover` (salvage a truncated file),
:mod:`~.cli` (the two subcommands), :mod:`~.testing` (a loopback relay and a synthetic
sim/autopilot session for tests and benchmarks).

File layout
-----------
- ``/mavlink/<sysid>/<compid>/<MSGNAME>``: every MAVLink message, JSON (see
  :mod:`gcs_tools.mavjson.schema`), schema ``mavlink.common.<MSGNAME>`` (jsonschema), channel
  metadata ``sysid``, ``compid``, ``msgid``, ``msgname``, ``dialect``; the MCAP message
  ``sequence`` is the MAVLink packet sequence number. Ids the dialect lacks go to
  ``/mavlink/<sysid>/<compid>/UNKNOWN_<msgid>`` (schema ``mavlink.UNKNOWN``, payload hex).
- Foxglove channels (``/tf``, ``/vehicle/pose``, ``/vehicle/location``, ``/reference/path``,
  ``/mission/waypoints``, ``/log``) with Foxglove's own schemas; frames in
  :mod:`gcs_tools.foxglove.derived`.
- Metadata ``auv-gcs.log`` (how the file was made and the time rule) at the start and
  ``auv-gcs.log.stats`` (counters) at a clean finish.

Time rule
---------
``log_time`` is sim time in ns, the clock of the network: it is the largest time field seen
so far in messages from the *clock sources* (the sim 250/191 and the autopilot 1/1):
``time_boot_ms`` (x 1e6) if the message has one, else ``time_usec`` (x 1e3); other time fields
(``time_unix_usec``) and other sources (ground stations) are ignored. Every message is logged
at the clock value after its own time field was taken into account, so log times are
monotonic in arrival order and a message that carries sim time t and is the newest is logged
at exactly t (in lockstep every state and command is exact). Messages without a time field,
or from other sources, get the latest sim time seen (0 before the first). If sim time goes
backwards by more than a second (the sim restarted) the clock holds its maximum and the
logger counts a ``clock regression`` (log one run per file).
``publish_time`` is the wall-clock receive time (ns since the Unix epoch), so real-time
factor and latency can be read from the file too.

Viewing in Foxglove
-------------------
Open the file; in the 3D panel set the display frame to ``world`` (ENU, z up) and show
``/vehicle/pose``, ``/reference/path``, ``/mission/waypoints`` (``/tf`` places ``ned`` and
``base_link``); the Map panel takes ``/vehicle/location``; the Log panel ``/log``. Plot the
sliding variables with message paths such as
``/mavlink/1/1/NAMED_VALUE_FLOAT{name=="s1"}.value`` and the commands with
``/mavlink/1/1/HIL_ACTUATOR_CONTROLS.controls[0]``. The logger joins with a MAV_TYPE_LOG
heartbeat (255/155), so it never counts as a ground station.
"""
