"""servo's errors: one base class, :class:`ServoError` (a ``ValueError``: every one is
a bad argument -- a joint that does not exist, a goal outside the bounds...).
Subclasses keep their names in their modules (``HumanoidError``, ``PlanningError``)."""

from __future__ import annotations


class ServoError(ValueError):
    """A bad request to servo (unknown joint, unreachable goal, bad parameter)."""
