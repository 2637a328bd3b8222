"""The hand-written part of the method pages (``docs/methods/``): each method's text (what it does in
the paper's symbols, its papers, its results here), the papers it cites, and the links and phrases they
share. ``docs.methods.generate`` puts them together with what each method config composes.
"""

from __future__ import annotations

from dataclasses import dataclass

REPLICATION = "{replication}"  # filled in when the page is made
CLAMPED = "the clamped robot (`clamped_unicycle`, not the configs' robot)"
CONFIGS_ROBOT = "the configs' robot (`soft_reversing_unicycle`)"


# ---------------------------------------------------------------------------------------------------------
# The papers (each with its BibTeX on docs/citing.md, under an anchor named by its key)


@dataclass(frozen=True)
class Paper:
    cite: str  # authors and year, as the text cites it
    title: str
    link: str


PAPERS = {
    "salimans2017evolution": Paper(
        "Salimans et al. 2017",
        "Evolution Strategies as a Scalable Alternative to Reinforcement Learning",
        "https://arxiv.org/abs/1703.03864",
    ),
    "gajewski2019evolvability": Paper(
        "Gajewski et al. 2019",
        "Evolvability ES: Scalable and Direct Optimization of Evolvability",
        "https://doi.org/10.1145/3321707.3321876",
    ),
    "katona2021quality": Paper(
        "Katona et al. 2021",
        "Quality Evolvability ES: Evolving Individuals With a Distribution of Well Performing and Diverse "
        "Offspring",
        "https://arxiv.org/abs/2103.10790",
    ),
    "deb2002fast": Paper(
        "Deb et al. 2002",
        "A Fast and Elitist Multiobjective Genetic Algorithm: NSGA-II",
        "https://doi.org/10.1109/4235.996017",
    ),
    "conti2017improving": Paper(
        "Conti et al. 2018",
        "Improving Exploration in Evolution Strategies for Deep Reinforcement Learning via a Population of "
        "Novelty-Seeking Agents",
        "https://arxiv.org/abs/1712.06560",
    ),
    "colas2020scaling": Paper(
        "Colas et al. 2020", "Scaling MAP-Elites to Deep Neuroevolution", "https://arxiv.org/abs/2003.01825"
    ),
    "mouret2015illuminating": Paper(
        "Mouret and Clune 2015",
        "Illuminating search spaces by mapping elites",
        "https://arxiv.org/abs/1504.04909",
    ),
    "tjanaka2023pyribs": Paper(
        "Tjanaka et al. 2023",
        "pyribs: A Bare-Bones Python Library for Quality Diversity Optimization",
        "https://arxiv.org/abs/2303.00191",
    ),
}


#: papers a method builds on (a sort, an archive, its library) rather than the method's own
SUPPORTING = {"deb2002fast", "mouret2015illuminating", "tjanaka2023pyribs"}


# ---------------------------------------------------------------------------------------------------------
# Each method's text: what it does (the paper's symbols, as on the index page), its papers, its results here.
# ``does`` takes its numbers from the composed config ({k}, {M}, ...: ``symbols``); ``assumes`` names the
# settings the text describes, so that a config that changes one fails here until the text says so.


@dataclass(frozen=True)
class Method:
    does: str  # one paragraph
    papers: tuple[str, ...]  # keys of PAPERS, its own first
    results: tuple[str, ...]  # one bullet each, numbers only as the study pages give them
    note: str = ""  # where the method comes from, when not from a paper of its own
    assumes: tuple[tuple[str, object], ...] = ()  # (a config key, the value the text describes)


STEP = "g = (1 / (P σ)) Σ_i u_i s_i ε_i"
NOVELTY = (
    "N_i = N(BC_i, A), the mean {distance} from BC_i to its k = {k} nearest entries of an archive A of past "
    "policies' BCs (each new centre's mean BC joins A when it is first measured)"
)
ME_LOOP = (
    "ME-ES (Colas et al. 2020) keeps a MAP-Elites archive (Mouret and Clune 2015) of policies over the BC, "
    "a grid of cells over the final (x, y), each holding the best policy found whose mean BC falls in it "
    "(pyribs' archives, Tjanaka et al. 2023). Its mutation is ES: from a parent cell's elite it runs "
    "{steps} ES generations (`steps_per_parent`) with a fresh Adam state; after each step only the new "
    "centre is measured ({episodes} noiseless episodes, `center_episodes`), its mean BC joins the novelty "
    "archive A, and it is offered to the grid, which takes it into an empty cell or over an elite of a "
    "strictly lower mean return. The step is ME-ES's code's, Σ_i u_i s_i ε_i / P (not divided by σ)."
)
EXPLORE = (
    "an explore phase ranks its offspring by their novelty N_i, the mean {distance} from BC_i to its "
    "k = {k} nearest entries of A, and chooses each parent cell c with probability 0.1 / C + 0.9 n_c / Σ n "
    "over the C filled cells, n_c being the novelty of c's elite against A for the 5 most novel elites "
    "and 0 for the others"
)
EXPLOIT = (
    "an exploit phase ranks the fitness F_i, and chooses each parent by the best-or-recent rule: with "
    "probability 0.5 (or while fewer than 5 cells are filled) the cell of the best training return (the "
    "best offspring return of the ES step that made its elite), otherwise one of the 2 best by that return "
    "of the last 5 cells discovered (of the later half while fewer than 10 are filled), in proportion to it"
)
ME_CODE = (("strategy.parent_rule", "code"), ("strategy.gradient_scale", "code"))
NSGA = (("objective.ranker.normalization", "population"), ("objective.ranker.crowding", True))
VARIANCE = (("objective.objectives.evolvability.centered_bc_ranks", False),)
CONTI = (("objective.objectives.novelty.archive_add", "center"),)

PAPER_STUDY = "[The paper's experiments](../studies/paper.md)"
ANT_STUDY = "[The paper's experiments](../studies/paper.md#the-ant-es-e-es-qe-es-three-tasks-5-seeds)"
TRAP_STUDY = "[the trap-size law](../studies/trap-size-law.md"
TRAP_STUDY_START = "[The trap-size law](../studies/trap-size-law.md"  # opening a sentence
SOFT = "[Why QE-ES falls back](../studies/fall-back.md#the-result-on-the-configs-robot)"
ME_STUDY = (
    "[An archive of policies](../studies/map-elites.md#the-deceptive-point-robot-7-methods-2-traps-10-seeds)"
)
ME_HUMANOID = (
    "[An archive of policies](../studies/map-elites.md"
    "#the-deceptive-mujoco-humanoid-me-es-explore-exploit-and-me-qe-es-one-seed-each)"
)
NOVELTY_STUDY = (
    "[Novelty beside evolvability](../studies/novelty.md"
    "#on-the-deceptive-point-robot-ns-es-nsr-es-and-nsra-es-10-seeds-beside-es-and-qe-es)"
)
NOVELTY_ANT = (
    "[Novelty beside evolvability](../studies/novelty.md"
    "#on-the-deceptive-ant-as-far-as-2-cores-go-es-qe-es-ns-es-nsr-es-and-nsra-es-3-seeds)"
)
NOT_RUN = "No study on this site has run this method yet."
NO_ESCAPE_ANT = (
    f"{NOVELTY_ANT} (3 seeds, P = 100, 30 generations): no offspring of any method escapes on the deceptive "
    "Ant."
)
ESCAPED = "escaped (some measured centre beyond x = 6 m)"

METHODS: dict[str, Method] = {
    "es": Method(
        does=(
            "ES (Salimans et al. 2017) climbs the expected fitness of a search distribution around one "
            "centre μ. Each generation it samples P mirrored offspring θ_i = μ + σ s_i ε_i (s_i = ±1, ε_i "
            "standard normal), runs one episode of each for its fitness F_i, turns the F_i into centered "
            f"ranks u_i = rank(F_i) / (P − 1) − 0.5, and steps μ with Adam along {STEP}. Fitness is all it "
            "ranks: the behaviour BC_i is measured and logged, and selects nothing."
        ),
        papers=("salimans2017evolution",),
        results=(
            f"{SOFT}, on {CONFIGS_ROBOT}: at the paper's trap ES is trapped in 10 of 10 seeds at 200 "
            "generations and at 800, never more than 0.1% of a generation past the wall. On the directional "
            "point robot every ES seed ends above every QE-ES seed: 27.21 ± 1.74 against 18.19 ± 3.49 at "
            "200 generations, 33.21 ± 0.66 against 21.89 ± 4.33 at 800.",
            f"{ME_STUDY}, on {CONFIGS_ROBOT}: {ESCAPED} in 0 of 10 seeds at the paper's trap and at the "
            "widest.",
            f"{PAPER_STUDY} and {TRAP_STUDY}), on {CLAMPED}: trapped in 10 of 10 seeds at P = 1,000, in 5 of "
            "5 at P = 10,000, and at every trap width.",
            f"{ANT_STUDY}, on the PyBullet Ant at P = 100 for 40 generations: 0.797 ± 0.366 m on the normal "
            "task, above E-ES in all 5 seeds; no offspring of any method reached the deceptive Ant's trap.",
            REPLICATION,
        ),
        assumes=(("objective.ranker.mode", "centered_ranks"),),
    ),
    "evolvability": Method(
        does=(
            "Evolvability ES in its variance form, MaxVar (Gajewski et al. 2019), climbs the evolvability "
            "of the centre μ, the spread of its offspring's behaviour, in place of their fitness. Each "
            "offspring θ_i = μ + σ s_i ε_i scores EVO_i = Σ_d (BC_i,d − mean_j BC_j,d)², whose mean over "
            "the population is the trace of the BC covariance; the centered ranks of EVO_i are the "
            f"utilities u_i and μ steps along ES's {STEP}. Fitness F_i is logged and ignored. This config "
            "ranks EVO_i, as the QE-ES paper's algorithm does; the E-ES code's variant (per-dimension "
            "centered ranks of BC, used directly as utilities) is "
            "`objective.objectives.evolvability.centered_bc_ranks=true` with "
            "`objective/ranker@objective.ranker=raw`."
        ),
        papers=("gajewski2019evolvability",),
        results=(
            f"{PAPER_STUDY[:-1]}#the-directional-claims-on-the-unicycle-es-e-es-qe-es-10-seeds-prediction-7)"
            f", on {CLAMPED}: on the directional point robot E-ES's final population mean fitness is "
            "3.29 ± 14.81, zero expected fitness as the paper claims (one-sample t-test p = 0.52).",
            f"{ANT_STUDY}, on the PyBullet Ant at P = 100 for 40 generations: 0.086 ± 0.149 m on the normal "
            "task, below ES in all 5 seeds, and −0.019 ± 0.057 on the directional Ant.",
            f"{TRAP_STUDY_START}#e-es-4-widths-10-seeds-the-only-sample-on-torchs-products), on "
            f"{CLAMPED}, its only sample: a majority of its offspring past the wall at some generation in "
            "10, 7, 5 and 2 of 10 runs from trap width / reach 0.086 to 0.7, and ending mostly past it in "
            "6 of 10 at the paper's trap.",
            REPLICATION,
        ),
        assumes=(*VARIANCE, ("objective.ranker.mode", "centered_ranks")),
    ),
    "entropy_evolvability": Method(
        does=(
            "Evolvability ES in its entropy form, MaxEnt (Gajewski et al. 2019), climbs a kernel-density "
            "estimate of the entropy of the offspring's behaviour. With b̃_i the per-dimension centered "
            "ranks of BC_i, K_ij = exp(−‖b̃_i − b̃_j‖² / h²) (bandwidth h = {h}, self-pairs included) and "
            "p_i = mean_j K_ij, offspring m's weight in the ascent of the entropy is "
            "w_m = −log p_m − mean_i (K_im / p_i). As in the E-ES code these weights are the utilities u_i "
            f"themselves (the raw ranker), not ranked again, and μ steps along ES's {STEP}."
        ),
        papers=("gajewski2019evolvability",),
        results=(
            f"{NOT_RUN} Its objective, beside fitness, is that of "
            "[QE-ES (entropy)](quality_entropy_evolvability.md), which the trap-size law measured.",
        ),
        assumes=(("objective.ranker.mode", "raw"),),
    ),
    "quality_evolvability": Method(
        does=(
            "Quality Evolvability ES (Katona et al. 2021) selects for fitness and evolvability together. "
            "Each offspring θ_i = μ + σ s_i ε_i has two scores, its fitness F_i and its variance "
            "evolvability EVO_i = Σ_d (BC_i,d − mean_j BC_j,d)² (E-ES's). NSGA-II's non-dominated sort "
            "(Deb et al. 2002) orders the offspring by front, and within a front by crowding distance "
            "(each objective normalised by its range over the population, boundary points first); the "
            "utilities u_i are linspace(+0.5, −0.5, P) along that order, and μ steps along ES's "
            f"{STEP}: towards offspring that are fit, spread out, or both. The aim is one centre whose "
            "offspring are both diverse and good, not an archive of them."
        ),
        papers=("katona2021quality", "deb2002fast"),
        results=(
            f"{SOFT}, on {CONFIGS_ROBOT}: at the paper's trap every run gets a majority of its offspring "
            "past the wall (10 of 10), 7 of 10 end mostly past it at 200 generations (Wilson 0.40–0.89) and "
            "4 of 10 at 800, every run going out and back (15 to 103 times over 800 generations); in 90% "
            "of its 352 returns the offspring left at the wall are over-represented at the top of "
            "NSGA-II's order. On the directional point robot it ends below ES in every seed (18.19 ± 3.49 "
            "against 27.21 ± 1.74 at 200 generations).",
            f"{ME_STUDY}, on {CONFIGS_ROBOT}: {ESCAPED} in 10 of 10 seeds at the paper's trap and at the "
            "widest (width / reach 0.7).",
            f"{PAPER_STUDY} and {TRAP_STUDY}#es-and-qe-es-4-widths-10-seeds), on {CLAMPED}: ending mostly "
            "past the wall in 5 of 10 seeds at the paper's trap (3 of 10 in the first sample), 0 of 5 at "
            "P = 10,000, and in 5, 4, 0 and 0 of 10 from trap width / reach 0.086 to 0.7: the trap-size law "
            "holds (narrow against wide, Fisher's exact p = 0.0012).",
            "[The MuJoCo robots](../studies/mujoco.md#what-came-out-the-deceptive-humanoid), one seed at "
            "P = 200 for 60 generations: on the deceptive Humanoid neither QE-ES nor ES reaches the trap; "
            "QE-ES's last-generation BC variance is 3.3 times ES's.",
            REPLICATION,
        ),
        assumes=(*NSGA, *VARIANCE),
    ),
    "quality_entropy_evolvability": Method(
        does=(
            "QE-ES (Katona et al. 2021) with the entropy form of evolvability: each offspring scores its "
            "fitness F_i and its MaxEnt weight w_i (E-ES entropy's: its share of the ascent of a "
            "kernel-density estimate of the entropy of the offspring's BCs, bandwidth h = {h}), and NSGA-II "
            "(Deb et al. 2002) ranks the two as QE-ES ranks F_i and EVO_i: fronts, then crowding distance, "
            f"utilities linspace(+0.5, −0.5, P) along that order, and ES's step {STEP}. The entropy "
            "rewards covering the behaviour space evenly rather than far."
        ),
        papers=("katona2021quality", "gajewski2019evolvability", "deb2002fast"),
        results=(
            f"{TRAP_STUDY_START}#the-entropy-qe-es-4-widths-10-seeds), on {CLAMPED}: a majority of "
            "its offspring past the wall at some generation in 10, 10, 3 and 0 of 10 runs from trap width / "
            "reach 0.086 to 0.7, ending mostly past it in 3, 2, 0 and 0 of 10; it fell back in 15 of the 20 "
            "narrow-trap runs that had a majority out.",
        ),
        assumes=NSGA,
    ),
    "novelty": Method(
        does=(
            f"NS-ES (Conti et al. 2018) ignores fitness and climbs novelty: {NOVELTY}. A meta-population of "
            "M = {M} agents, each with its own centre θ^m and Adam state, shares A; each generation one "
            "agent m is chosen with probability p_m = N(b(θ^m), A) / Σ_j N(b(θ^j), A), the novelty of its "
            "centre's BC, its P offspring θ_i = θ^m + σ s_i ε_i are ranked by the centered ranks of N_i, "
            f"and only θ^m steps along {STEP}."
        ),
        papers=("conti2017improving",),
        results=(
            f"{NOVELTY_STUDY}, on {CLAMPED}: some agent's centre got past the wall in 10 of 10 seeds "
            "(ES: 0 of 10), and 7 of 10 end with the final population mostly past it; its final population "
            "mean fitness is 3.5 ± 16.6, some seeds running forwards and others backwards.",
            f"{ME_STUDY}, on {CONFIGS_ROBOT}: {ESCAPED} in 10 of 10 seeds at both traps, covering as much "
            "of the grid as ME-ES explore at the paper's trap (coverage 0.02255 ± 0.00028 against "
            "0.02211 ± 0.00056).",
            f"{NOVELTY_ANT} (3 seeds, P = 100, 30 generations): no offspring of any method escapes on the "
            "deceptive Ant, and NS-ES's offspring get no farther from the start than ES's (1.40 ± 0.19 m "
            "against 1.30 ± 0.59 m).",
            REPLICATION,
        ),
        assumes=(*CONTI, ("objective.ranker.mode", "centered_ranks")),
    ),
    "novelty_fitness": Method(
        does=(
            "NSR-ES (Conti et al. 2018) ranks fitness and novelty together: "
            "u_i = {w0} r(F_i) + {w1} r(N_i), with r the centered ranks, F_i the fitness and "
            f"{NOVELTY}. It runs on NS-ES's meta-population of M = {{M}} agents: each generation one "
            "agent, chosen with probability proportional to the novelty of its centre's BC, is the only "
            "one to step along g."
        ),
        papers=("conti2017improving",),
        results=(
            f"{NOVELTY_STUDY}, on {CLAMPED}: some agent's centre got past the wall in 10 of 10 seeds, but "
            "only 3 of 10 end with the final population mostly past it; best final centre 13.3 ± 10.6 m.",
            NO_ESCAPE_ANT,
        ),
        assumes=CONTI,
    ),
    "novelty_fitness_adaptive": Method(
        does=(
            "NSRA-ES (Conti et al. 2018) adapts the weight between fitness and novelty: "
            f"u_i = w r(F_i) + (1 − w) r(N_i), with r the centered ranks, F_i the fitness and {NOVELTY}. "
            "w starts at {w_start} (fitness alone); after {patience} generations without a better centre "
            "fitness it falls by δ = {delta} towards novelty, and it rises by δ each time the centre fitness "
            "improves. The meta-population of M = {M} agents is NS-ES's."
        ),
        papers=("conti2017improving",),
        results=(
            f"{NOVELTY_STUDY}, on {CLAMPED}: it stayed at the wall in 9 of 10 seeds, and 0 of 10 end "
            "mostly past it; its weight reached 0.5 or less only between generations 107 and 129, too late "
            "at 200 generations for this trap.",
            NO_ESCAPE_ANT,
        ),
        assumes=(*CONTI, ("objective.ranker.initial_weight", 1.0)),
    ),
    "quality_novelty": Method(
        does=(
            "Quality novelty ranks fitness and novelty by NSGA-II on one centre μ: each offspring scores "
            f"its fitness F_i and its novelty {NOVELTY}, and NSGA-II's fronts and crowding distance "
            "(Deb et al. 2002) order them into utilities u_i as QE-ES orders F_i and EVO_i; μ steps along "
            "ES's g."
        ),
        papers=("katona2021quality", "conti2017improving", "deb2002fast"),
        note=(
            "It comes from the QE authors' later code (`quality_innovation`), not from a paper of its own: "
            "cite QE-ES's paper for the ranking and Conti et al.'s for novelty."
        ),
        results=(NOT_RUN,),
        assumes=(*NSGA, *CONTI),
    ),
    "quality_evolvability_novelty": Method(
        does=(
            "Quality evolvability novelty ranks three objectives in one NSGA-II order on one centre μ: the "
            "fitness F_i, the variance evolvability EVO_i = Σ_d (BC_i,d − mean_j BC_j,d)² and the novelty "
            f"{NOVELTY}. Fronts, then crowding distance (Deb et al. 2002), give the utilities u_i, and μ "
            "steps along ES's g."
        ),
        papers=("katona2021quality", "conti2017improving", "deb2002fast"),
        note=(
            "It comes from the QE authors' later code (`quality_evo_var_innovation`), not from a paper of "
            "its own: cite QE-ES's paper for the ranking and Conti et al.'s for novelty."
        ),
        results=(NOT_RUN,),
        assumes=(*NSGA, *VARIANCE, *CONTI),
    ),
    "me_es_explore": Method(
        does=f"{ME_LOOP} The explore variant runs explore phases only: {EXPLORE}.",
        papers=("colas2020scaling", "mouret2015illuminating", "tjanaka2023pyribs"),
        results=(
            f"{ME_STUDY}, on {CONFIGS_ROBOT}: {ESCAPED} in 10 of 10 seeds at the paper's trap and at the "
            "widest, with a best fitness of 27.24 ± 0.66 m at the paper's trap (explore-exploit: "
            "30.07 ± 0.25 m) and coverage 0.02211 ± 0.00056.",
        ),
        assumes=ME_CODE,
    ),
    "me_es_exploit": Method(
        does=(
            f"{ME_LOOP} The exploit variant runs exploit phases only: {EXPLOIT}. The novelty archive A "
            "is kept and logged, but ranks nothing."
        ),
        papers=("colas2020scaling", "mouret2015illuminating", "tjanaka2023pyribs"),
        results=(
            f"{ME_STUDY}, on {CONFIGS_ROBOT}: escaped in 0 of 10 seeds at both traps, as ES; its coverage "
            "and QD score equal ES's (coverage 0.0004589 against 0.0004468 at the paper's trap).",
        ),
        assumes=ME_CODE,
    ),
    "me_es_explore_exploit": Method(
        does=(
            f"{ME_LOOP} The explore-exploit variant takes the phases in turn, a parent each, from exploit "
            f"as ME-ES's code does: {EXPLOIT}; {EXPLORE}."
        ),
        papers=("colas2020scaling", "mouret2015illuminating", "tjanaka2023pyribs"),
        results=(
            f"{ME_STUDY}, on {CONFIGS_ROBOT}: {ESCAPED} in 10 of 10 seeds at the paper's trap and at the "
            "widest, with the highest best fitness at the paper's trap, 30.07 ± 0.25 m.",
            f"{ME_HUMANOID}, one seed at P = 200 for 60 generations: on the deceptive MuJoCo Humanoid its "
            "best measured centre reached 0.620 m (the front wall is at 5.4 m), its archive 3 cells.",
        ),
        assumes=ME_CODE,
    ),
    "me_qe_es": Method(
        does=(
            f"{ME_LOOP} ME-QE-ES puts QE-ES in place of ME-ES's emitter, the QE paper's future work (\"an "
            'archive of diverse and evolvable individuals"): every phase is exploit, whose offspring '
            "are ranked on F_i and EVO_i by NSGA-II as QE-ES ranks them, with parents chosen by ME-ES's "
            "best-or-recent rule. The novelty archive A is kept and logged, but ranks nothing."
        ),
        papers=("katona2021quality", "colas2020scaling", "mouret2015illuminating", "tjanaka2023pyribs"),
        note="No paper describes it: cite QE-ES's and ME-ES's.",
        results=(
            f"{ME_STUDY}, on {CONFIGS_ROBOT}: {ESCAPED} in 10 of 10 seeds at the paper's trap and at the "
            "widest; at the paper's trap its best centre ends beyond QE-ES's final centre in 10 of 10 "
            "seeds, and its coverage is above QE-ES's on average (0.01421 ± 0.0031 against "
            "0.01154 ± 0.0027).",
            f"{ME_HUMANOID}, one seed at P = 200 for 60 generations: on the deceptive MuJoCo Humanoid its "
            "best measured centre reached 0.718 m, and its last generation's BC variance is 1.9 times ME-ES "
            "explore-exploit's.",
        ),
        assumes=(*ME_CODE, *NSGA, *VARIANCE),
    ),
    "me_qe_es_explore_exploit": Method(
        does=(
            f"{ME_LOOP} ME-QE-ES explore-exploit takes two phases in turn, a parent each, from exploit. "
            "Exploit ranks F_i and EVO_i by NSGA-II (QE-ES), with ME-ES's best-or-recent parents; explore "
            "ranks the novelty N_i (the mean {distance} to the k = {k} nearest entries of A) and EVO_i by "
            "NSGA-II, novelty in the place of fitness as ME-ES's explore puts it in the place of return, "
            "with ME-ES's novelty-biased parents."
        ),
        papers=("katona2021quality", "colas2020scaling", "mouret2015illuminating", "tjanaka2023pyribs"),
        note="No paper describes it: cite QE-ES's and ME-ES's.",
        results=(NOT_RUN,),
        assumes=(*ME_CODE, *NSGA, *VARIANCE),
    ),
}
