"""References for the laws: the paper's analytic trajectories and mission references."""

from autopilot.guidance.analytic import (
    REFERENCES,
    CircleReference,
    LineReference,
    Reference,
    paper_reference,
)

__all__ = ["REFERENCES", "CircleReference", "LineReference", "Reference", "paper_reference"]
