"""Train with ES / E-ES / QE-ES: ``python train.py objective=quality_evolvability env=deceptive_point``."""

from qe.cli import main

if __name__ == "__main__":
    main()
