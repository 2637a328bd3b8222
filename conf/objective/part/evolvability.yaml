# Variance evolvability EVO_i = Σ_d (BC_i,d − mean BC_d)², as in the QE-ES paper's algorithm; the E-ES
# code's variant (centered_bc_ranks=true with the raw ranker) uses per-dimension BC ranks instead.
_target_: qe.objectives.VarianceEvolvability
centered_bc_ranks: false
