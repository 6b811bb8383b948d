"""Preloaded by the forkserver of ``twin sweep``'s worker pools (twin.studies.sweep): a worker forked for a pool
that an interruption stopped meanwhile ends without a traceback (twin.engine.processes.quiet_abandoned_starts)."""

from twin.engine.processes import quiet_abandoned_starts

quiet_abandoned_starts()
