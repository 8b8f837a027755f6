params:
  m_base: 0.15356655823348314
  k_geo_col: 0.5999126969214735
  k_geo_limit: 0.010808451118385994
  k_geo_self: 0.01237248931615453
  k_fin_col: 0.011910268703015892
  k_fin_limit: 0.01399486294607975
  k_fin_self: 0.026995910877540837
  beta_geo_col: 4
  beta_geo_limit: 2
  beta_geo_self: 2
  beta_fin_col: 4
  beta_fin_limit: 5
  beta_fin_self: 4
  alpha_b: 0.7293481846311913
  B_min: 0.447641630601727
  B_max: 10.794551454330179
  r_shift: 0.08448371206483452
  ex_factor: 20.570007712381436
  w_goal_position: 1.0
  w_goal_orientation: 5.0
meta:
  planner: ur5
  spec_hash: 5e4dc722807fcad9d0b5ef850d28412f0e95b07a1088b693c0737d3e838f0759
  study: ur5-table-s0-k1
  trial: 54
  cost: 0.28599466738514584
  objective:
    kind: episodes
    planner: ur5
    spec_hash: 5e4dc722807fcad9d0b5ef850d28412f0e95b07a1088b693c0737d3e838f0759
    scenario: table
    seeds:
    - 0
    weights:
      dist: 0.7
      path: 0.1
      clear: 0.2
    duration: null
  manual_cost: 0.3015136330334004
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
    chosen: trial 54
    cost: 1.28331559960673
    start_cost: 2.2533439709157816
  scenario: table
  dof: 6
