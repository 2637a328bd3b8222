"""QE-ES: Evolution Strategies that select for evolvability (ES, E-ES, QE-ES)."""
