params:
  m_base: 0.0020199545734484597
  k_geo_col: 0.027523193886030382
  k_geo_limit: 0.12541589067605866
  k_geo_self: 0.028502129195187926
  k_fin_col: 0.7845264686536505
  k_fin_limit: 0.30072237591987344
  k_fin_self: 0.09217539444876272
  beta_geo_col: 1
  beta_geo_limit: 4
  beta_geo_self: 4
  beta_fin_col: 5
  beta_fin_limit: 5
  beta_fin_self: 4
  alpha_b: 0.846327905659228
  B_min: 0.18728512099499503
  B_max: 18.90090214525901
  r_shift: 0.09425362838415231
  ex_factor: 6.740191307109527
  w_goal_position: 1.0
  w_goal_orientation: 5.0
meta:
  planner: ur5
  spec_hash: 5e4dc722807fcad9d0b5ef850d28412f0e95b07a1088b693c0737d3e838f0759
  study: ur5-tracking-s0-k1
  trial: 18
  cost: 0.4278449205081273
  objective:
    kind: episodes
    planner: ur5
    spec_hash: 5e4dc722807fcad9d0b5ef850d28412f0e95b07a1088b693c0737d3e838f0759
    scenario: tracking
    seeds:
    - 0
    weights:
      dist: 0.7
      path: 0.1
      clear: 0.2
    duration: null
  manual_cost: 0.4878070386597008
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
    chosen: trial 18
    cost: 0.4431726397026532
    start_cost: 0.5023587328567853
  scenario: tracking
  dof: 6
