"""QE-ES from a Python script, no Hydra: build the parts, then the ask → evaluate → tell loop."""

from qe.algorithm.es import Sampling
from qe.algorithm.open_es import OpenES
from qe.algorithm.rankers import NSGA2Ranker
from qe.algorithm.selection import Selection
from qe.evaluation.tasks import FunctionTask
from qe.objectives import Fitness, VarianceEvolvability
from qe.run.evaluator import Evaluator

task = FunctionTask("qe.envs.functions:sphere", dim=10)  # fitness −‖θ − 1‖², BC (θ_0, θ_1)
strategy = OpenES(task.init_params, Sampling(population=200, seed=0))  # σ 0.02, Adam: the paper's
selection = Selection({"fitness": Fitness(), "evolvability": VarianceEvolvability()}, NSGA2Ranker())
evaluator = Evaluator(task)  # this process; a torch.distributed group's ranks share the work alike

for generation in range(100):
    request = strategy.ask(generation)
    evaluated = evaluator.generation(request)  # the offspring's episodes and the centre's beside them
    utilities = selection.utilities(evaluated.offspring, request.phase)
    strategy.tell(request, utilities, evaluated.offspring)

print(f"centre's fitness {float(evaluated.center.fitness.mean()):.3f}")
