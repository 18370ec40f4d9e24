"""Command-line options of the navigation filter, shared by the programs that fly the laws
(``auv-experiment`` and ``auv-autopilot``)::

    --navigation {direct,ekf}   what the laws fly on: the measured state as it comes
                                (default) or the filter's estimate
    --nav-params YAML           the filter's parameters (NavParams fields; default: built in)
"""

from __future__ import annotations

import argparse

from autopilot.navigation import NAVIGATION_MODES
from autopilot.navigation.params import NavParams, load_nav_params
from autopilot.validation import ParameterError


def add_navigation_args(ap: argparse.ArgumentParser) -> None:
    """Add ``--navigation`` and ``--nav-params`` (module text) to ``ap``."""
    nav = ap.add_argument_group("navigation (what the laws see)")
    nav.add_argument("--navigation", choices=NAVIGATION_MODES, default="direct",
                     help="'direct': the sensors' state, each channel held at its latest "
                          "sample (default); 'ekf': the navigation filter's estimate from "
                          "DVL, AHRS and position fixes")
    nav.add_argument("--nav-params", default=None, metavar="YAML",
                     help="navigation filter parameters (NavParams fields; default: the "
                          "built-in figures); only with --navigation ekf")


def nav_params_from_args(args: argparse.Namespace) -> NavParams | None:
    """The filter's parameters of the options (None: the defaults).

    Raises
    ------
    ParameterError
        An unreadable or invalid file (file and field named), or a file without
        ``--navigation ekf``.
    """
    if args.nav_params is None:
        return None
    if args.navigation != "ekf":
        raise ParameterError("--nav-params: the filter's parameters need --navigation ekf")
    return load_nav_params(args.nav_params)


__all__ = ["add_navigation_args", "nav_params_from_args"]
