params:
  m_base: 0.01723261543944206
  k_geo_col: 0.053820729085343876
  k_geo_limit: 0.029640474320013314
  k_geo_self: 0.01637044668972398
  k_fin_col: 0.010847466941293047
  k_fin_limit: 0.014474088523418227
  k_fin_self: 0.01218020746008738
  beta_geo_col: 4
  beta_geo_limit: 5
  beta_geo_self: 2
  beta_fin_col: 2
  beta_fin_limit: 5
  beta_fin_self: 3
  alpha_b: 0.6847796443613929
  B_min: 0.40299527637648125
  B_max: 6.733829650214045
  r_shift: 0.06441010105884558
  ex_factor: 2.3436278920086275
  w_goal_position: 1.0
  w_goal_orientation: 5.0
meta:
  planner: ur5
  spec_hash: 5e4dc722807fcad9d0b5ef850d28412f0e95b07a1088b693c0737d3e838f0759
  study: ur5-ring-s0-k1
  trial: 44
  cost: 0.3064445661500728
  objective:
    kind: episodes
    planner: ur5
    spec_hash: 5e4dc722807fcad9d0b5ef850d28412f0e95b07a1088b693c0737d3e838f0759
    scenario: ring
    seeds:
    - 0
    weights:
      dist: 0.7
      path: 0.1
      clear: 0.2
    duration: null
  manual_cost: 0.31741817070489464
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
    chosen: trial 44
    cost: 0.30611286860486847
    start_cost: 0.31914434031836125
  scenario: ring
  dof: 6
