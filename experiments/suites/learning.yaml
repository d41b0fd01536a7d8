# The learning comparison (issue 6): RL agents against the planner baselines on held-out random
# objects, N = 25 .. 75.
#
#   armtable experiments run learning --out results/learning
#
# PLACEHOLDER: the agents do not exist yet (issue 5). Their entries below are part of the
# schema (`agent: <checkpoint path>`, optional `label`); the runner runs every other entry,
# writes them to results.csv and report.md, lists the agent runs there as failed
# ("agents are not available yet (issue 5)") and then exits with that error (exit code 2).
# Rerunning the same command once agents exist runs only the agent entries.
#
# Held-out objects: random_instance(N, default_rng(seed)) with seeds 9001..9003. Training draws
# its instances from the environments' own generators (envs/generator.py: the env's np_random
# or default_rng([pool_seed, i])), never from these seeds; the paper objects use 101..106.
#
# Baselines: the planner methods of Table II. A nearest-neighbour goal order is not a planner
# method yet; add it here when it is.
name: learning
description: "RL agents vs planner baselines on held-out random objects (agents: issue 5)"
time_limit: 60
seeds: [0]
instances:
  - random: {goals: [25, 50, 75], seeds: [9001, 9002, 9003]}
methods:
  - gm
  - rs_dm1
  - dm
  - agent: agents/checkpoints/goal_ordering_ppo.zip
    label: ppo_order
  - agent: agents/checkpoints/pointer_attention.pt
    label: pointer
