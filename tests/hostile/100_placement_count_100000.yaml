# exit: 2
# error: cannot place 100000 agents 0.3 apart: at most 1361 fit in the region
# note: must fail fast, not run for minutes
agents: [{kind: unicycle, count: 100000}]
