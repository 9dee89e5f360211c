"""The director's errors: one base class, :class:`DirectorError`.

Every mistake a user can make in a story, a behaviour's call or a run folder raises
a subclass; the CLI catches the base and prints its message (never a traceback).
Subclasses keep their historical names (``StoryError`` in :mod:`director.story`,
``EngineError`` in :mod:`director.engine`, ...); the ones shared by several modules
live here.
"""

from __future__ import annotations

from hpts.errors import did_you_mean as _did_you_mean


class DirectorError(Exception):
    """A user-facing mistake met by the director (story, behaviour call, run folder)."""

    #: a behaviour's call failing with it reads ``file:line:col: primitive x() failed:
    #: MESSAGE``, without the class name (:mod:`hpts.phases`' host-call convention)
    user_facing = True


class AgentError(DirectorError, ValueError):
    """A behaviour asked an agent for something that cannot be (bad name, bad point)."""


class BridgeError(DirectorError, ValueError):
    """A behaviour named something the story does not have, or gave a bad argument."""


def did_you_mean(word: object, choices) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``choices`` to ``word`` (difflib,
    ratio >= 0.6), or ``""``: the hint of every director message -- the one hint of the
    code base, :func:`hpts.errors.did_you_mean`, on the words' ``str``."""
    return _did_you_mean(str(word), [str(c) for c in choices])
