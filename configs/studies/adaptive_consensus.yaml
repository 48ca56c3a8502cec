# What does consensus between Voronoi neighbours (the adaptive law's zeta term, the thesis' stated
# future work) buy? The thesis' adaptive scenario (configs/thesis/ch4_adaptive_random.yaml: the
# bimodal density unknown to the agents, each agent learning its own estimate) from 20 seeded random
# starts, without consensus (zeta = 0) and with it (zeta = 1): the final average parameter error,
# the spread of the agents' estimates and the final partition energy under the true density.
# 40 runs; about 6 min on two cores (a run takes about 15 s).
name: adaptive_consensus
scenario: configs/thesis/ch4_adaptive_random.yaml
axes:
  - {name: zeta, key: adaptive.zeta, values: [0, 1]}
repetitions: {count: 20, seed: 1, random_starts: true}
fields: [parameter_error_final, estimate_spread_final, cost_centroid_final]
bands: param_error
