"""Co-evolve the biped's body and controller (the paper's experiment B).

    python experiments/coevolve.py --preset quick
    python experiments/coevolve.py --pop 100 --generations 300
    python experiments/coevolve.py --resume runs/<name>
"""

from pinojax import _stops

if __name__ == "__main__":
    # Importing JAX takes seconds: a signal meanwhile ends the program with one line too
    _stops.catch("coevolve")
    _stops.saying(" before the run began: nothing was written")
    from pinojax.cli import coevolve_main, run_program

    run_program(coevolve_main)
