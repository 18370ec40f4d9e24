"""Analysis of logged SITL runs (``auv-gcs analyze``): an MCAP file -> a typed result.

The stages, one module each:

- :mod:`~gcs_tools.analysis.reader`: the needed MCAP channels -> decoded messages -> arrays.
- :mod:`~gcs_tools.analysis.alignment`: the reference at the state sample times (matched or
  interpolated), series paired by sim time.
- :mod:`~gcs_tools.analysis.arrivals`: the mission start and end, the mission held, the
  per-waypoint arrivals, the legs and the cross-track distance.
- :mod:`~gcs_tools.analysis.report`: :func:`analyze_file` (the stages above -> an
  :class:`AnalysisResult` with a JSON-ready summary of metrics).
- :mod:`~gcs_tools.analysis.result`: :class:`AnalysisResult` and its time series.
- :mod:`~gcs_tools.analysis.text`: :func:`comparison_table`, :func:`format_report`.
- :mod:`~gcs_tools.analysis.plots`: :func:`write_plots` (figures, overlaid).
- :mod:`~gcs_tools.analysis.cli`: the ``auv-gcs analyze`` subcommand.

The names below are importable from this package; they are loaded on first use, so that
importing the subcommand (``auv-gcs --help``) does not import numpy and the analysis.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from gcs_tools.analysis.alignment import match_reference
    from gcs_tools.analysis.arrivals import NavItem, arrivals_from_positions
    from gcs_tools.analysis.plots import velocity_errors, write_plots
    from gcs_tools.analysis.reader import AnalysisError, decode_filters, read_channels
    from gcs_tools.analysis.report import analyze_file, analyze_files, scheme_from_name
    from gcs_tools.analysis.result import (
        AnalysisResult,
        ControlSeries,
        SlidingSeries,
        TrackSeries,
    )
    from gcs_tools.analysis.text import comparison_table, format_report

_EXPORTS = {
    "AnalysisError": "reader", "read_channels": "reader", "decode_filters": "reader",
    "match_reference": "alignment",
    "NavItem": "arrivals", "arrivals_from_positions": "arrivals",
    "AnalysisResult": "result", "ControlSeries": "result", "SlidingSeries": "result",
    "TrackSeries": "result", "analyze_file": "report", "analyze_files": "report",
    "comparison_table": "text", "format_report": "text", "scheme_from_name": "report",
    "velocity_errors": "plots", "write_plots": "plots",
}
"""Public name -> the stage module that defines it."""

__all__ = [
    "AnalysisError", "AnalysisResult", "ControlSeries", "NavItem", "SlidingSeries",
    "TrackSeries", "analyze_file", "analyze_files", "arrivals_from_positions",
    "comparison_table", "decode_filters", "format_report", "match_reference", "read_channels",
    "scheme_from_name", "velocity_errors", "write_plots",
]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{module}"), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
