"""Learning agents for goal ordering and table angles, their training and one evaluation.

- :mod:`armtable.agents.features` - what the pointer model sees: node features, the move-time matrix;
- :mod:`armtable.agents.attention` - the attention model of Kool et al. (ICLR 2019): a transformer
  encoder over home and the goals, a pointer decoder over the unvisited goals, any N;
- :mod:`armtable.agents.reinforce` - its training: imitation of LKH on the move-time matrix, then
  REINFORCE (leave-one-out or greedy-rollout baseline) on that matrix or on GM's true T,
  resumable run directories;
- :mod:`armtable.agents.goal_attention` - the size-invariant MaskablePPO policy of ``GoalOrdering-v1``:
  goals as tokens of one encoder, one shared scoring head, any N;
- :mod:`armtable.agents.imitation` - behaviour cloning and DAgger of a teacher (greedy_move) in an env;
- :mod:`armtable.agents.ppo` - sb3-contrib's MaskablePPO on ``GoalOrdering-v1`` and ``TableAngle-v1``;
- :mod:`armtable.agents.policy_file` - the weights-only policy file beside each MaskablePPO zip
  (``X.zip`` -> ``X.policy.pt``): what evaluation reads instead of unpickling the zip;
- :mod:`armtable.agents.policies` - agents and baseline orders behind one ``plan(instance)`` interface;
- :mod:`armtable.agents.evaluate` - orders placed by a planner method, verified, written with a CSV;
  used by ``armtable evaluate`` and by the experiments runner's ``agent:`` entries;
- :mod:`armtable.cli.learn` - ``armtable train``, ``armtable evaluate`` and ``armtable convert-checkpoint``.

Shipped checkpoints are in ``agents/checkpoints/`` (its README gives the command that
reproduces each). Dependencies: agents -> envs -> planners; nothing here imports experiments.
"""

__all__: list[str] = []
