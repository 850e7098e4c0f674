# recipe=wide: many parallel rollouts per cycle for a GPU learner (jacta-train task=<name> recipe=wide device=cuda).
# 32x the paper's data per cycle, with the paper's update-to-data ratio and demo share kept (configs/train.yaml):
#   paper: 40 updates x 256 samples / (2 rollouts x 75 steps)  = 68.3 samples per new transition
#   wide:  160 updates x 2048 samples / (64 rollouts x 75 steps) = 68.3
# demo_ratio (0.25 of the cycle's episodes) is a share, so it scales with the rollouts. 64 worlds stay on the CPU's
# mujoco backend beside a CUDA learner (env_device=auto). An epoch is 10 such cycles (48 000 env steps).
rollouts: 64
updates: 160
batch_size: 2048
cycles: 10
