"""The sweep's own ``LocalCluster`` closes without a worker's heartbeat traceback on stderr.

When a ``LocalCluster`` closes, a worker's heartbeat already in flight can find the scheduler's
stream closed; ``distributed.worker`` then logs "Failed to communicate with scheduler during
heartbeat." with a traceback at ERROR (an open upstream race, dask/distributed#7105, seen in our
CI once in a few hundred sweeps). Nothing is lost (every result has arrived by then) but a user
reads a traceback. The plugin below drops exactly that record on the workers of a cluster the
sweep made itself; a user's own scheduler (``--scheduler``) is left as its owner configured it.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

from distributed.diagnostics.plugin import WorkerPlugin

if TYPE_CHECKING:
    from distributed import Worker

#: the one message dropped (distributed/worker.py, ``Worker.heartbeat``)
HEARTBEAT_FAILED = "Failed to communicate with scheduler during heartbeat."


class HeartbeatAtClose(logging.Filter):
    """Drops the heartbeat-failure record of ``distributed.worker``; every other record passes."""

    def filter(self, record: logging.LogRecord) -> bool:
        return record.getMessage() != HEARTBEAT_FAILED


class QuietClose(WorkerPlugin):
    """Installs :class:`HeartbeatAtClose` on each worker's ``distributed.worker`` logger."""

    idempotent = True
    name = "cosim-quiet-close"

    def setup(self, worker: Worker) -> None:
        log = logging.getLogger("distributed.worker")
        if not any(isinstance(f, HeartbeatAtClose) for f in log.filters):
            log.addFilter(HeartbeatAtClose())
