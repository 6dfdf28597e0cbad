"""A plug-in problem that records being imported: it writes the file named by
PINOJAX_RECORDER_MARK. The fault tests name it in a run folder's config.json, which must never
make pinojax import it (a run folder is data), and on a command line, which may."""

import os
import pathlib

if os.environ.get("PINOJAX_RECORDER_MARK"):
    pathlib.Path(os.environ["PINOJAX_RECORDER_MARK"]).write_text("imported")

from zdt_problem import make  # noqa: E402,F401
