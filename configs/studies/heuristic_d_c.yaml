# Thesis Chapter 5: how strong (d) and how lasting (decay c) must the boundary-distance term of the
# heuristic phi' = phi + d exp(-c t) D(q) be to keep agents inside the notch region? The thesis'
# 15-agent team on the notch (configs/thesis/ch5_nonconvex_heuristic.yaml) from 30 seeded random
# starts clustered in the corner square [0, 1.5]^2 (like the thesis' unit-square start, which is
# what drives agents across the notch), for every d and c: time outside the region (summed over the
# agents), the farthest excursion and the final partition energy. d = 0 is plain Lloyd (c has no
# effect there). Runs stop at 30 s: excursions happen early, the costs have settled by then.
# 360 runs; about 35 min on two cores (a heuristic run takes about 15 s, a plain one 1 s).
name: heuristic_d_c
scenario: configs/thesis/ch5_nonconvex_heuristic.yaml
set:
  timing.stop_time: 30
axes:
  - {name: d, key: nonconvex.heuristic.d, values: [0, 1, 2, 4]}
  - {name: c, key: nonconvex.heuristic.c, values: [0.25, 0.5, 1]}
repetitions: {count: 30, seed: 1}
generate:
  - generator: cluster_starts          # every group at random in [0, 1.5]^2, the repetition's seed
    args: {seed: seed, x: 0, y: 0, size: 1.5}
fields: [time_outside, max_excursion, cost_centroid_final]
figures:
  - {kind: lines, field: time_outside, x: d, color: c}
  - {kind: heatmap, field: time_outside, x: d, y: c}
