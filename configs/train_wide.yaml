# recipe=wide: many parallel rollouts per cycle for a GPU learner (jacta-train task=<name> recipe=wide device=cuda).
# 32x the paper's data per cycle, with the paper's update-to-data ratio and demo share kept (configs/train.yaml):
#   paper: 40 updates x 256 samples / (2 rollouts x 75 steps)  = 68.3 samples per new transition
#   wide:  160 updates x 2048 samples / (64 rollouts x 75 steps) = 68.3
# demo_ratio (0.25 of the cycle's episodes) is a share, so it scales with the rollouts. The target networks move
# as far per update as in the paper: tau 0.05 once per 40 updates is 1 - 0.95^4 = 0.185 once per 160.
# 64 worlds stay on the CPU's mujoco backend beside a CUDA learner (env_device=auto). An epoch is 10 cycles
# (48 000 env steps). Measured once on an H200 with tau 0.05 (benchmarks/results/gpu_20261221/): success 0.9 at
# epoch 3, not held; this tau is not measured yet.
rollouts: 64
updates: 160
batch_size: 2048
tau: 0.185
cycles: 10
