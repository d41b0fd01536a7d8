# The paper's comparison (Gueta et al., section V, Table II, Figs. 6 and 7): the six search
# methods on the six objects obj1..obj6 (N = 25, 25, 50, 50, 75, 75; fixed seeds, the same on
# every machine).
#
#   armtable experiments run paper --out results/paper                       # 60 s limit
#   armtable experiments run paper --out results/paper-1200 --time-limit 1200   # the paper's limit
#
# Time limit. The paper stops each run's calculation at 1200 s. Every run here converges (the
# 2-opt loop over cluster orders finds no better neighbour) long before that: with --workers 2
# on a 2-core machine the slowest run took 40 s while other jobs loaded it (12.5 s when quiet).
# So this suite uses 60 s, which gives the same working times as 1200 s. A run that does hit
# the limit (a slower or busier machine) is counted in report.md and flagged in results.csv
# (time_limit_reached); rerun with --time-limit 1200 into a new folder for the paper's
# setting. All 36 runs took 5.5 min (busy) and 2.4 min (quiet) with --workers 2.
#
# one_branch stays false (every IK branch per table angle): with one branch per angle obj1 has
# no collision-free path in this cell.
#
# Copy this file to make your own suite; the schema is documented in experiments/suite.py.
name: paper
description: Table II methods on the paper's objects obj1..obj6 (Figs. 6 and 7)
time_limit: 60
seeds: [0]
instances: [obj1, obj2, obj3, obj4, obj5, obj6]
methods: [gm, dm, rs_gm1, rs_dm1, rs_gm2, rs_dm2]
