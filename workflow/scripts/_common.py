"""Set-up shared by the workflow scripts: thread limits and logging to the rule's log file.

Snakemake's ``script:`` directive puts this folder on ``sys.path``, so scripts import it as
``from _common import start``. :func:`start` must run before numpy, numba or torch are
imported, so that they use only the threads the rule was given.
"""

from __future__ import annotations

import logging
import os
import sys
import time
from typing import Any

THREAD_VARIABLES = (
    "OMP_NUM_THREADS",
    "MKL_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "NUMBA_NUM_THREADS",
)


def start(snakemake: Any) -> logging.Logger:
    """Limit threads to ``snakemake.threads``, send stdout, stderr and logging to the log file.

    Returns the rule's logger; an uncaught exception's traceback ends up in the log file too,
    which Snakemake names when the job fails.
    """
    threads = str(max(1, int(snakemake.threads)))
    for name in THREAD_VARIABLES:
        os.environ[name] = threads
    stream = open(snakemake.log[0], "w", buffering=1)  # closed when the job ends
    sys.stdout = sys.stderr = stream
    logging.basicConfig(
        stream=stream,
        level=logging.INFO,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        force=True,
    )
    logging.captureWarnings(True)
    logger = logging.getLogger(f"workflow.{snakemake.rule}")
    wildcards = ", ".join(f"{k}={v}" for k, v in snakemake.wildcards.items())
    logger.info("rule %s (%s), %s thread(s)", snakemake.rule, wildcards or "no wildcards", threads)
    return logger


class Timer:
    """Wall-clock seconds since creation, for log lines."""

    def __init__(self) -> None:
        self.t0 = time.perf_counter()

    def __str__(self) -> str:
        return f"{time.perf_counter() - self.t0:.2f} s"
