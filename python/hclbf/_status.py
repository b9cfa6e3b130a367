"""The kinds of decision a filter step reports (``step(...)["status"]``)."""

from __future__ import annotations

from enum import Enum


class Status(str, Enum):
    """What the filter did at a step. A ``str``, so ``out["status"] == "accepted"`` holds;
    ``out["status_text"]`` has the filter's own words (the infeasibility and its fallback,
    or the status of an escape)."""

    ACCEPTED = "accepted"  # the nominal kept (bit for bit)
    PROJECTED = "projected"  # replaced by the filter's projection / QP, or scaled onto the speed bound
    INFEASIBLE = "infeasible"  # no command meets the constraints: the fallback was applied
    ESCAPING = "escaping"  # inside a region about to appear: driven out (docs/FILTERS.md)
    UNFILTERED = "unfiltered"  # filter "none": the nominal sent unchanged

    def __str__(self) -> str:
        return self.value
