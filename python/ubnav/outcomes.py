"""How a mission ends: each outcome the runtime records (``Outcome`` in the Rust core), the
summary field that counts it, how reports name it and the colour they draw it in. The
evaluation summaries, the reports' outcome chart, end labels and sweep panels read this table."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class OutcomeKind:
    outcome: str
    # The summaries' field of its share of the runs; None for outcomes only a real vehicle has
    # (a pilot, a take-off), which evaluations, all simulated, never see.
    rate: str | None
    label: str
    colour: str
    # Drawn in every outcome chart (the paper's four); the others only when some run had them.
    always_drawn: bool = False


OUTCOMES = (
    OutcomeKind("detected", "success_rate", "target detected", "#2ca02c", always_drawn=True),
    OutcomeKind("collision", "collision_rate", "collision", "#d62728", always_drawn=True),
    OutcomeKind("out_of_region", "out_of_region_rate", "left the region", "#ff7f0e", always_drawn=True),
    OutcomeKind("timeout", "timeout_rate", "time limit", "#9e9e9e", always_drawn=True),
    OutcomeKind("link_lost", "link_lost_rate", "link lost", "#8c564b"),
    OutcomeKind("geofence", "geofence_rate", "geofence", "#9467bd"),
    OutcomeKind("aborted", "aborted_rate", "aborted", "#17becf"),
    OutcomeKind("failed", "failed_rate", "error", "#000000"),
    OutcomeKind("preempted", None, "pilot took over", "#e377c2"),
    OutcomeKind("takeoff_failed", None, "take-off failed", "#bcbd22"),
)

# The outcomes evaluations count, in summary order.
SUMMARISED = tuple(k for k in OUTCOMES if k.rate is not None)


def label(outcome: str) -> str:
    """How reports name ``outcome`` (an unknown one as it is)."""
    return next((k.label for k in OUTCOMES if k.outcome == outcome), outcome)
