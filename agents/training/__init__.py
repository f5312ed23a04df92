"""Learned approach policies: Stable-Baselines3 training, behaviour cloning and evaluation.

Modules, each importing only those listed before it:

* :mod:`agents.training.config`: :class:`~agents.training.config.TrainConfig`, seeds and limits;
* :mod:`agents.training.plots`: the learning curve of a run;
* :mod:`agents.training.evaluation`: seeded episodes, worker processes, the comparison with the
  scripted rescuer (``rover-rescue evaluate``);
* :mod:`agents.training.imitation`: scripted demonstrations and behaviour cloning;
* :mod:`agents.training.callbacks`: checkpoints and the periodic held-out evaluation;
* :mod:`agents.training.train`: one training run (``rover-rescue train``).

The command-line glue lives in :mod:`agents.app.train_commands`; loading a trained
policy in :mod:`agents.learned`.
"""
