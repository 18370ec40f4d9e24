"""Desired velocities (eq. (9); derivatives eq. (15), eq. (16), eq. (17)) and the
sliding-mode laws (pure functions)."""

from autopilot.control.gains import (
    SCHEMES,
    TERMINAL_SCHEMES,
    ControllerConfig,
    FTSMCGains,
    Guards,
    KinematicGains,
    NTSMCGains,
    SMCGains,
    TSMCGains,
    default_config,
    load_gains,
)
from autopilot.control.laws import LawOutput, LawStatus, law_step, surfaces
from autopilot.control.reference import Reference, RefSample

__all__ = [
    "SCHEMES",
    "TERMINAL_SCHEMES",
    "ControllerConfig",
    "FTSMCGains",
    "Guards",
    "KinematicGains",
    "LawOutput",
    "LawStatus",
    "NTSMCGains",
    "RefSample",
    "Reference",
    "SMCGains",
    "TSMCGains",
    "default_config",
    "law_step",
    "load_gains",
    "surfaces",
]
