"""director: the engine -- world, stories, agents, the hpts<->servo bridge,
recording, rendering, replay and CLI.  The only package importing both
``hpts`` and ``servo``."""
