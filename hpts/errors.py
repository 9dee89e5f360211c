"""The one error base class of the hpts room.

Every error hpts raises on purpose derives from :class:`HptsError`:

* :class:`hpts.diagnostics.CompileError` -- a behaviour program that does not
  compile (``.diagnostics``: every finding, ``file:line:col``);
* :class:`hpts.expr.HptsRuntimeError` -- a behaviour that failed while running
  (``.loc``: where);
* :class:`hpts.budget.BudgetError` -- a resource-budget limit reached (a
  runtime error naming the limit);
* the tools' errors: :class:`hpts.signatures.SignatureError`,
  :class:`hpts.graph.GraphError`, :class:`hpts.lsp.HostError`,
  :class:`hpts.scxml.ScxmlError` / :class:`hpts.scxml.ExprError`;
* :class:`HptsInternalError` (:class:`hpts.fmt.FormatError`) -- hpts's own check of
  its work failed: a bug, reported as one (exit 70).

``tests/test_architecture.py`` checks that every exception class of the room
derives from it (internal control-flow signals that never leave their module
excepted, listed there).

A host catches ``HptsError`` to tell the author's mistakes from its own bugs
(anything else is an internal error: exit code 70 in the CLI).
"""

from __future__ import annotations

from collections.abc import Iterable


class HptsError(Exception):
    """Base of every error the hpts room raises for a user's input."""


def did_you_mean(name: str, candidates: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``candidates`` to ``name`` (difflib,
    ratio >= 0.6), or ``""``: the one hint of every hpts message (compiler, command
    line)."""
    import difflib  # only for a mistake (start-up time of a clean `hpts check`)

    close = difflib.get_close_matches(name, sorted(set(candidates)), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


class HptsInternalError(HptsError):
    """A check of hpts's own work failed -- a bug of ours, never the user's (e.g.
    :class:`hpts.fmt.FormatError`: the formatter would change a file's meaning).  The
    command line reports it as an internal error (exit 70), not as the user's."""
