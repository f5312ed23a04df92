"""The ``rover-rescue train`` options both engines' argument handlers need to know by name."""

from __future__ import annotations

#: ``rover-rescue train`` options that set the TrainConfig field of the same name when given.
HYPERPARAMETER_OPTIONS = (
    "max_steps",
    "near_start_probability",
    "learning_rate",
    "batch_size",
    "gamma",
    "net_arch",
    "ent_coef",
    "tau",
    "buffer_size",
    "learning_starts",
    "train_freq",
    "gradient_steps",
    "n_sampled_goal",
    "goal_selection_strategy",
    "torch_threads",
    "max_wall_minutes",
)
