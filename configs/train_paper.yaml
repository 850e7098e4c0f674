# recipe=paper: the paper's Table 3 per cycle, as configs/train.yaml holds it (named, to compare with recipe=wide):
# 2 rollouts of 75 steps, 40 updates of 256, tau 0.05 once per cycle, 50 cycles per epoch.
rollouts: 2
updates: 40
batch_size: 256
tau: 0.05
cycles: 50
