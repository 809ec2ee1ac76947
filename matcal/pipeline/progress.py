"""How a pipeline reports a step: to the caller's callback, else to its logger."""
from __future__ import annotations

import logging
from typing import Callable, Optional

__all__ = ["say"]


def say(progress: Optional[Callable[[str], None]], msg: str, log: logging.Logger) -> None:
    """Send ``msg`` to ``progress`` (the CLI prints it) or, without one, to ``log`` at INFO."""
    if progress is not None:
        progress(msg)
    else:
        log.info(msg)
