"""Train with ES / E-ES / QE-ES: ``python train.py objective=quality_evolvability env=deceptive_point``."""

import sys

from qe.run import portable

if __name__ == "__main__":
    try:
        portable.reexec(sys.argv[1:])  # before numpy and torch load, where portable=true asks for it
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    from qe.run.cli import main

    main()
