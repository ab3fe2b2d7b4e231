"""Configurations pinned as issue 11 measured them, so the checker's tests do not move when the
shipped presets are re-derived (their values are the ``paper`` and ``tuned`` presets of that day)."""

from pregme.control import get_preset


def paper_as_in_issue(**change):
    """The paper's parameters with the ESOs fed the allocated command (no motor model)."""
    return get_preset("paper").replace(**{"name": "paper-as-in-issue-11", "motor_model": False, **change})


def tuned_as_in_issue(**change):
    """The ``tuned`` preset the issue flew: the paper's gains and envelopes, α_v = 1, ε_v = 0.05,
    α_ω = 1, ε_ω = 0.03, the allocated command as the ESOs' input."""
    return get_preset("paper").replace(**{"name": "tuned-as-in-issue-11", "motor_model": False,
                                          "position": {"alpha": (1.0,) * 3, "eps": (0.05,) * 3},
                                          "attitude": {"alpha": (1.0,) * 3, "eps": (0.03,) * 3}, **change})


def tuned_before_coupling(**change):
    """The ``tuned`` preset re-derived against the margins alone (before the coupling entered the
    feasibility check): K_p 2.7, Λ_p 1.5, ε_v 0.1, K_q 14.5, Λ_q 4, ε_ω 0.0025, ω_d filter 0.2 s,
    α = 1. It left the position envelope in mixology (0.71 % paper, 9.6 % q940) and on q940's cart."""
    return get_preset("paper").replace(**{"name": "tuned-before-coupling",
                                          "position": {"alpha": (1.0,) * 3, "eps": (0.1,) * 3, "K": (2.7,) * 3,
                                                       "Lambda": (1.5,) * 3},
                                          "attitude": {"alpha": (1.0,) * 3, "eps": (0.0025,) * 3, "K": (14.5,) * 3,
                                                       "Lambda": (4.0,) * 3},
                                          "omega_d_filter_s": 0.2, **change})
