"""Orbax, kept quiet: its logging off the terminal, its failures as one line, and the array
reads it abandons collected without their tracebacks."""

import contextlib
import gc
import logging
import pathlib
import re
import sys
from collections.abc import Iterator


def brief(error: BaseException) -> str:
    """An exception as one short line (tensorstore messages run over many lines). Where the
    cut drops the operating system's reason (tensorstore puts "No space left on device
    [os_error_code='28']" after long paths), the reason is kept."""
    text = " ".join(str(error).split()).split(" See full TensorStore details")[0]
    brief = f"{type(error).__name__}: {text[:160]}{'...' if len(text) > 160 else ''}"
    reason = (re.search(r"(?:OS error|Errno) \d+\]?:? ?[A-Za-z][^\]\"':]*", text)
              or re.search(r"[A-Za-z][A-Za-z ]*[A-Za-z] \[os_error_code='?\d+'?\]", text))
    if reason and reason.group(0) not in brief:
        brief += f" ({reason.group(0).strip()})"
    return brief


#: Where orbax's own error reports of a run go (its tracebacks), instead of the terminal.
ORBAX_LOG = "orbax.log"


class DivertToFile(logging.Filter):
    """Drops every record from the terminal, appending those of ERROR and above to a file (its
    writes may fail too, on a full disk: then the records are lost, quietly)."""

    def __init__(self, path: pathlib.Path | None):
        super().__init__()
        self.path = path

    def filter(self, record: logging.LogRecord) -> bool:
        if self.path is not None and record.levelno >= logging.ERROR:
            try:
                with open(self.path, "a") as f:
                    f.write(logging.Formatter("%(asctime)s %(levelname)s %(message)s")
                            .format(record) + "\n")
            except OSError:
                pass
        return False


@contextlib.contextmanager
def quiet(log_path: pathlib.Path | None = None) -> Iterator[None]:
    """Keeps orbax's absl logging off the terminal during our calls: INFO and WARNING chatter
    goes, errors (whose causes reach the caller as one-line exceptions) go to `log_path`."""
    logger = logging.getLogger("absl")
    level = logger.level
    logger.setLevel(max(level, logging.ERROR))
    divert = DivertToFile(log_path)
    logger.addFilter(divert)
    try:
        yield
    finally:
        logger.removeFilter(divert)
        logger.setLevel(level)


def collect_abandoned_reads() -> None:
    """Collects the array reads orbax abandons when one read fails, without their tracebacks.

    orbax 0.12.13 (``serialization._read_array_index_and_device_put``) turns any BaseException,
    GeneratorExit included, into an Exception, so each sibling read left suspended by a failed
    restore prints "Exception ignored in: <coroutine ...>" whenever it is garbage collected.
    Collect them now and drop exactly those reports.
    """
    previous_hook = sys.unraisablehook

    def hook(unraisable):
        if getattr(unraisable.object, "__qualname__", None) != "_read_array_index_and_device_put":
            previous_hook(unraisable)

    sys.unraisablehook = hook
    try:
        gc.collect()
    finally:
        sys.unraisablehook = previous_hook
