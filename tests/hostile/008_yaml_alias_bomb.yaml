# exit: 2
# error: once its aliases are expanded
# note: a billion-laughs alias bomb, 1 KB of text
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
name: [&a0 [1,2,3,4,5,6,7,8,9], &a1 [*a0,*a0,*a0,*a0,*a0,*a0,*a0,*a0,*a0], &a2 [*a1,*a1,*a1,*a1,*a1,*a1,*a1,*a1,*a1], &a3 [*a2,*a2,*a2,*a2,*a2,*a2,*a2,*a2,*a2], &a4 [*a3,*a3,*a3,*a3,*a3,*a3,*a3,*a3,*a3], &a5 [*a4,*a4,*a4,*a4,*a4,*a4,*a4,*a4,*a4], &a6 [*a5,*a5,*a5,*a5,*a5,*a5,*a5,*a5,*a5], &a7 [*a6,*a6,*a6,*a6,*a6,*a6,*a6,*a6,*a6], &a8 [*a7,*a7,*a7,*a7,*a7,*a7,*a7,*a7,*a7], &a9 [*a8,*a8,*a8,*a8,*a8,*a8,*a8,*a8,*a8]]
