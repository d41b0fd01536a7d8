# Beyond the paper (issue 8): joint optimisation of order and configurations, and the peers a
# user would try instead, beside the best paper methods, on the paper's objects obj1..obj6.
#
#   armtable experiments run beyond --out results/beyond --workers 1
#
# Run it with one worker when the calc times matter: joint uses its whole limit (60 s), and two
# workers on a 2-core machine halve each one's speed. benchmarks/beyond.py makes the same
# comparison with the lower bound, the gaps and joint's anytime curves.
name: beyond
description: joint, robotsp, gtsp and gtsp_lkh against dm and rs_dm1 on obj1..obj6
time_limit: 60
seeds: [0]
instances: [obj1, obj2, obj3, obj4, obj5, obj6]
methods:
  - dm
  - rs_dm1
  - joint
  - robotsp
  - {method: gtsp, time_limit: 20}
  - gtsp_lkh
