"""The paper's experiments on this stack, one command each (run from the repository root):

    python -m benchmarks.paper fig2               # Fig. 2 + appendix twin: search progress vs nodes
    python -m benchmarks.paper ablation_horizon   # Appendix C: fixed extension horizons vs varying
    python -m benchmarks.paper ablation_beta      # fixed Pareto β vs the varying range
    python -m benchmarks.paper ablation_subgoals  # goals / extensions from 1/900 to 900/1
    python -m benchmarks.paper ablation_actions   # action-type combinations g, rg, rpg, rp, p, pg, r
    python -m benchmarks.paper ablation_rewards   # proximity x reachability reward scaling (heat map)
    python -m benchmarks.paper fig3               # Fig. 3 + twin: demos 25 %, imitation, pure DDPG
    python -m benchmarks.paper her                # HER 50 % / 80 % against demos and pure DDPG
    python -m benchmarks.paper demo_schedule      # fixed, decreasing, first-epoch-only demos
    python -m benchmarks.paper demo_ratio         # demos 0, 10, 25, 50, 75, 100 % in the replay buffer
    python -m benchmarks.paper pretraining        # pre-training settings (1), (2), (3) against demos 25 %
    python -m benchmarks.paper table_timing       # Table 6: planning and training wall times
    python -m benchmarks.paper table_lengths      # Table 5: planner and policy solution lengths
    python -m benchmarks.paper table_imitation    # App. C.3.4: the pre-trained policy π_IL alone

Common options: ``--tasks box_push,planar_hand`` (default: the four planar tasks), ``--seeds 5``,
``--device cpu``; ``python -m benchmarks.paper --help`` lists the rest. Units (one search, demo-planning
run or training run per task, setting and seed) go under ``runs/paper/`` and are skipped once done, so
an interrupted command continues where it stopped; results go to
``benchmarks/results/paper/<experiment>_<device>.{json,png}`` (tables: ``.json`` and ``.md``).
"""
