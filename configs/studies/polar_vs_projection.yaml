# Thesis section 3.5: is the polar inner controller of the unicycles (eq. 3.7) better than the
# projection law (eq. 3.5-3.6)? The thesis' 15-agent team (5 single integrators, 5 double
# integrators, 5 unicycles, configs/thesis/ch3_uniform_random.yaml) from 50 seeded random starts,
# each start once with every unicycle on each law: the final partition energy H_centroid and the
# time until every agent is within timing.tolerance of its centroid and at rest.
# 100 runs; about 2 minutes on two cores.
name: polar_vs_projection
scenario: configs/thesis/ch3_uniform_random.yaml
axes:
  - name: law
    key: agents.2.controller          # the unicycle group of the thesis team
    values: [polar, projection]
repetitions:
  count: 50
  seed: 1
  random_starts: true                 # every group placed at random with the repetition's seed
fields: [cost_centroid_final, time_to_converge, settling_time]
