# The learning comparison (issues 5, 16): RL agents against the planner baselines on 20 held-out
# random objects, N = 25 .. 75, and 6 held-out objects of another distribution (uneven faces,
# random tool spin).
#
#   armtable experiments run learning --out results/learning
#
# Held-out objects: random_instance(N, default_rng(seed)) with seeds 9001..9004 and 9101..9102.
# Training draws its objects from pools seeded 7000/7001 (pointer) and 7100/7101, 7200/7201,
# 7300/7301 (PPO's mixture: paper-like, two uneven face weightings): default_rng([pool_seed, i]),
# never these seeds; the paper objects use 101..106.
#
# Each agent entry names a shipped checkpoint (agents/checkpoints/README.md says how each was
# trained) or a baseline order; `placement` is the planner method that places an order (one
# order, no outer loop); `decode: sample` keeps the best of `samples` sampled orders (by the T of
# GM's placement of each: the pointer's choice; a PPO agent's own episodes are GM's placement).
name: learning
description: "RL agents vs planner baselines on 20 held-out random objects, N = 25..75"
time_limit: 60
seeds: [0]
instances:
  - random: {goals: [25, 37, 50, 62, 75], seeds: [9001, 9002, 9003, 9004]}
  # another distribution, held out too: uneven faces (weights no training pool uses), random tool spin
  - random: {goals: [25, 50, 75], seeds: [9101, 9102], random_spin: true, face_weights: "top=1,-x=3,+y=1,-y=2"}
methods:
  # baselines: an order, placed by a planner method
  - {agent: nearest_neighbour, label: nn_gm, placement: gm}
  - {agent: greedy_move, label: greedy_move_gm, placement: gm}
  - {agent: clustered_lkh, label: lkh_gm, placement: gm}
  - {agent: matrix_lkh, label: matrix_lkh_gm, placement: gm}
  - {agent: clustered_lkh, label: lkh_rs_dm1, placement: rs_dm1}
  - {agent: clustered_lkh, label: lkh_dm, placement: dm}  # the paper's first order placed exactly: ppo_angle's target
  - {agent: matrix_lkh, label: matrix_lkh_rs_dm1, placement: rs_dm1}
  # the paper's whole pipeline with its best method: outer loop over cluster orders, 60 s limit
  - rs_dm1
  # agents
  - {agent: agents/checkpoints/pointer_attention.pt, label: pointer_gm, placement: gm}
  - {agent: agents/checkpoints/pointer_attention.pt, label: pointer_s16_gm, placement: gm, decode: sample, samples: 16}
  - {agent: agents/checkpoints/pointer_attention.pt, label: pointer_s16_rs_dm1, placement: rs_dm1, decode: sample, samples: 16}
  - {agent: agents/checkpoints/pointer_attention.pt, label: pointer_s16_sel_rs_dm1, placement: rs_dm1, decode: sample, samples: 16, select: rs_dm1}
  - {agent: agents/checkpoints/ppo_goal_ordering.zip, label: ppo_order_gm, placement: gm}
  - {agent: agents/checkpoints/ppo_goal_ordering.zip, label: ppo_order_s16_gm, placement: gm, decode: sample, samples: 16}
  - {agent: agents/checkpoints/ppo_table_angle.zip, label: ppo_angle}
  # agents + a local search: 2-opt on the cheapest-move matrix before the placement
  - {agent: agents/checkpoints/pointer_attention.pt, label: pointer_s16_2opt_rs_dm1, placement: rs_dm1, decode: sample, samples: 16, improve: 2opt}
  - {agent: nearest_neighbour, label: nn_2opt_rs_dm1, placement: rs_dm1, improve: 2opt}
