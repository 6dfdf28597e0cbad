from pinojax.cli import main, run_program

run_program(main)
