# jacta-train defaults (jacta_rl/train.py documents every key; paper Table 3). Override at the CLI:
#   jacta-train task=box_push_friction demos=runs/plan/bp/demos demo_ratio=0.25 device=cuda
cycles: 50
rollouts: 2
updates: 40
batch_size: 256
actor_lr: 0.001
critic_lr: 0.001
tau: 0.05
action_l2: 1.0
gamma: 0.98
absorbing_success: true
random_action_probability: 0.3
noise_std: 0.2
eval_episodes: 10
demo_strategy: fixed
demo_ratio: 0.25
her_fraction: 0.0
goal_bias: 1.0
activation: tanh  # or relu, the paper's (Appendix B); tanh learned faster here (docs/learning.md)
device: auto
update_mode: auto  # eager | fused | graph; auto: graph on CUDA, fused otherwise (jacta_rl/update.py)
env_device: auto  # auto: the CPU beside a CUDA learner for a handful of worlds
backend: auto
seed: 0
torch_threads: 0
