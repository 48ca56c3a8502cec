# Thesis section 6.2: which class of non-convexity does the heuristic solve? A family of notch
# regions (the square [0, 10]^2 with a notch cut from its top edge, depth x width on a grid; the
# thesis' notch is depth 5, width 10/3; 3.34 in this grid) and three ways to partition them: plain Voronoi cells
# clipped to the region, the thesis' heuristic (d = 2, c = 0.5) and geodesic cells. The thesis'
# team and unit-square start (configs/thesis/ch5_nonconvex.yaml); the figure: time outside the
# region against the notch's depth, one line per partition, one panel per width.
# 27 runs; the geodesic ones take about 100 s each (the plain ones 1 s, the heuristic ones 25 s):
# about 10 min on two cores, or 2 min with `--skip partition=geodesic` (resume later without it).
name: notch_family
scenario: configs/thesis/ch5_nonconvex.yaml
axes:
  - {name: depth, values: [2.5, 5, 7.5]}
  - {name: width, values: [1.5, 3.34, 6]}
  - name: partition
    key: nonconvex
    values:
      plain: {heuristic: {d: 0}, partition: euclidean}
      heuristic: {heuristic: {d: 2, c: 0.5, clock: seconds}, partition: euclidean}
      geodesic: {partition: geodesic, resolution: 0.1}
generate:
  - {generator: notch, args: {depth: depth, width: width}}
fields: [time_outside, max_excursion, cost_geodesic_final]
figures:
  - {kind: lines, field: time_outside, x: depth, color: partition, panels: width,
     title: "Time outside the region: plain, heuristic and geodesic cells on notches of every depth and width"}
  - {kind: heatmap, field: time_outside, x: depth, y: width, panels: partition}
