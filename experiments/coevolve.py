"""Co-evolve the biped's body and controller (the paper's experiment B).

    python experiments/coevolve.py --preset quick
    python experiments/coevolve.py --pop 100 --generations 300
    python experiments/coevolve.py --resume runs/<name>
"""


from pinojax.cli import coevolve_main, run_program

if __name__ == "__main__":
    run_program(coevolve_main)
