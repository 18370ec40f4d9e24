"""Closed-form reaching and settling times of sliding-mode dynamics (paper Appendix A).

These are the formulas the paper uses to check its simulations; the tests check them
against numerical integration, and the reproduction report sets them beside the measured
times.
"""

from __future__ import annotations

from math import log


def reaching_time(s0: float, W: float) -> float:
    """Reaching time (s) of ``S' = -W sign(S)`` from ``S(0) = s0``: ``|s0| / W``, eq. (60)."""
    return abs(s0) / W


def tsm_settling_time(x1_tr: float, beta: float, q: int, p: int, t_r: float = 0.0) -> float:
    """Settling time (s) on the TSM surface ``x1' = -beta x1^(q/p)``, Lemma 1, eq. (A.4).

    ``t_s = t_r + p / (beta (p - q)) |x1(t_r)|^((p - q) / p)``.
    """
    return t_r + p / (beta * (p - q)) * abs(x1_tr) ** ((p - q) / p)


def ftsm_settling_time(x1_tr: float, alpha: float, beta: float, q: int, p: int,
                       t_r: float = 0.0) -> float:
    """Settling time (s) on the FTSM surface ``x1' = -alpha x1 - beta x1^(q/p)``, eq. (A.7).

    ``t_s = t_r + p / (alpha (p - q)) ln((alpha |x1(t_r)|^((p - q)/p) + beta) / beta)``.
    """
    return t_r + p / (alpha * (p - q)) * log(
        (alpha * abs(x1_tr) ** ((p - q) / p) + beta) / beta)
