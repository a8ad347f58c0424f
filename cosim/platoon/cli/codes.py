"""The command line's exit statuses: 0 done, 1 a run or output that failed, 2 bad input."""

from __future__ import annotations

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
