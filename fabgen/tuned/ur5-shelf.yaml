params:
  m_base: 0.04946291326101232
  k_geo_col: 0.01616735493228698
  k_geo_limit: 0.013785920763648866
  k_geo_self: 0.07889420570849211
  k_fin_col: 0.013106336062379535
  k_fin_limit: 0.011337446378727883
  k_fin_self: 0.11496116226583346
  beta_geo_col: 3
  beta_geo_limit: 4
  beta_geo_self: 4
  beta_fin_col: 4
  beta_fin_limit: 4
  beta_fin_self: 3
  alpha_b: 0.6534357602870263
  B_min: 0.11111154362720194
  B_max: 6.172037501989527
  r_shift: 0.080072169236899
  ex_factor: 6.286112377536481
  w_goal_position: 1.0
  w_goal_orientation: 5.0
meta:
  planner: ur5
  spec_hash: 5e4dc722807fcad9d0b5ef850d28412f0e95b07a1088b693c0737d3e838f0759
  study: ur5-shelf-s0-k1
  trial: 35
  cost: 0.3128566602643785
  objective:
    kind: episodes
    planner: ur5
    spec_hash: 5e4dc722807fcad9d0b5ef850d28412f0e95b07a1088b693c0737d3e838f0759
    scenario: shelf
    seeds:
    - 0
    weights:
      dist: 0.7
      path: 0.1
      clear: 0.2
    duration: null
  manual_cost: 0.3206763174342055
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
    chosen: trial 35
    cost: 0.3135420589771932
    start_cost: 0.3338563023672161
  scenario: shelf
  dof: 6
