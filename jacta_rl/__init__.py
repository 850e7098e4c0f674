"""jacta_rl: the TorchRL side of jacta-warp (environment, demonstration buffers, collectors, DDPG).

It builds on jacta_warp and never the other way round.
"""
