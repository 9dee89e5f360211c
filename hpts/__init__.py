"""hpts: a behaviour language of hierarchical, parallel state machines with time
and resources (after HPTS, Donikian; Lamarche & Donikian 2002).

It knows nothing of cameras or humanoids: a host (the engine, or the stub host
of ``hpts run``) registers primitives and event sources.  See ``LANGUAGE.md``.
"""

__version__ = "0.1.0"
