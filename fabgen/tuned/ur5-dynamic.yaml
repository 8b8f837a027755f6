params:
  m_base: 0.4745389244048352
  k_geo_col: 0.9699772680071406
  k_geo_limit: 0.25009155068926175
  k_geo_self: 0.03523855936119625
  k_fin_col: 0.7920169799102222
  k_fin_limit: 0.05814309320142274
  k_fin_self: 0.27047763793080326
  beta_geo_col: 3
  beta_geo_limit: 5
  beta_geo_self: 3
  beta_fin_col: 1
  beta_fin_limit: 4
  beta_fin_self: 4
  alpha_b: 0.25665595489681026
  B_min: 0.13648418569681348
  B_max: 12.143421518943113
  r_shift: 0.09044850128479316
  ex_factor: 23.25253822314504
  w_goal_position: 1.0
  w_goal_orientation: 5.0
meta:
  planner: ur5
  spec_hash: 5e4dc722807fcad9d0b5ef850d28412f0e95b07a1088b693c0737d3e838f0759
  study: ur5-dynamic-s0-k1
  trial: 50
  cost: 0.3111541107403863
  objective:
    kind: episodes
    planner: ur5
    spec_hash: 5e4dc722807fcad9d0b5ef850d28412f0e95b07a1088b693c0737d3e838f0759
    scenario: dynamic
    seeds:
    - 0
    weights:
      dist: 0.7
      path: 0.1
      clear: 0.2
    duration: null
  manual_cost: 0.6193768689640488
  validation:
    seeds:
    - 2000000
    - 2000001
    - 2000002
    - 2000003
    - 2000004
    - 2000005
    - 2000006
    - 2000007
    - 2000008
    - 2000009
    chosen: trial 50
    cost: 0.42141331187902475
    start_cost: 0.5373314475604265
  scenario: dynamic
  dof: 6
