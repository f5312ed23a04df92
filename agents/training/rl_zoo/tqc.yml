# RL Zoo hyperparameters for the goal-conditioned approach task:
#   python -m rl_zoo3.train --algo tqc --env RoverRescue/ApproachGoal-v0 --gym-packages rescue_env \
#       --conf-file agents/training/rl_zoo/tqc.yml
# The values of the shipped SAC + HER run (agents/policies/approach_goal_sac.json), with TQC's critics.
RoverRescue/ApproachGoal-v0:
  n_timesteps: !!float 45000
  policy: 'MultiInputPolicy'
  buffer_size: 200000
  batch_size: 256
  gamma: 0.95
  learning_rate: !!float 1e-3
  tau: 0.05
  learning_starts: 1000
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: "dict(goal_selection_strategy='future', n_sampled_goal=4)"
  policy_kwargs: "dict(net_arch=[256, 256])"
  env_kwargs:
    near_start_probability: 0.25
