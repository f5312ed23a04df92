"""Learned rescuer policies: Stable-Baselines3 training, behaviour cloning and evaluation.

Modules, each importing only those listed before it:

* :mod:`agents.training.config`: :class:`~agents.training.config.TrainConfig`, tasks,
  algorithms, their defaults, seeds and limits;
* :mod:`agents.training.models`: the untrained PPO, SAC or TQC model of a run (HER);
* :mod:`agents.training.plots`: the learning curve of a run;
* :mod:`agents.training.evaluation`: seeded Approach-v0 episodes, worker processes, the
  comparison with the scripted rescuer (``rover-rescue evaluate --task approach``);
* :mod:`agents.training.goal_evaluation`: policies side by side on the same ApproachGoal-v0
  starts (``rover-rescue evaluate``);
* :mod:`agents.training.imitation`: scripted demonstrations and behaviour cloning;
* :mod:`agents.training.callbacks`: checkpoints and the periodic held-out evaluation;
* :mod:`agents.training.run_record`: what ``training.json`` records, the command line;
* :mod:`agents.training.train`: one training run (``rover-rescue train``).

The command-line glue lives in :mod:`agents.app.train_commands`; loading a trained
policy as a mission rescuer in :mod:`agents.learned`.
"""
