"""`python -m pinojax show|refine|coevolve ...` (`pinojax.cli.main`)."""

import sys

from pinojax import _stops

# Importing JAX takes seconds: a signal meanwhile ends the program with one line too
_stops.catch("coevolve" if sys.argv[1:2] == ["coevolve"] else "pinojax")
if sys.argv[1:2] == ["coevolve"]:
    _stops.saying(" before the run began: nothing was written")

from pinojax.cli import main, run_program  # noqa: E402

run_program(main)
