# A function task: env.fn names a callable from (P, D) parameters to {"fitness": (P,), "bc": (P, d)}.
name: function
fn: qe.envs.functions:sphere
dim: 10
init_std: 1.0
paper_generations: 200
task:
  _target_: qe.evaluation.tasks.FunctionTask
  fn: ${..fn}
  dim: ${..dim}
  init_std: ${..init_std}
