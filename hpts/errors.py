"""The one error base class of the hpts room.

Every error hpts raises on purpose derives from :class:`HptsError`:

* :class:`hpts.diagnostics.CompileError` -- a behaviour program that does not
  compile (``.diagnostics``: every finding, ``file:line:col``);
* :class:`hpts.expr.HptsRuntimeError` -- a behaviour that failed while running
  (``.loc``: where);
* :class:`hpts.budget.BudgetError` -- a resource-budget limit reached (a
  runtime error naming the limit).

A host catches ``HptsError`` to tell the author's mistakes from its own bugs
(anything else is an internal error: exit code 70 in the CLI).
"""

from __future__ import annotations


class HptsError(Exception):
    """Base of every error the hpts room raises for a user's input."""
