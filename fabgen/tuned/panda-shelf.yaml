params:
  m_base: 0.028568766090968322
  k_geo_col: 0.45454714547851527
  k_geo_limit: 0.018501587973739096
  k_geo_self: 0.017580075144896727
  k_fin_col: 0.033427188661755314
  k_fin_limit: 0.015079527175111062
  k_fin_self: 0.06991429171516698
  beta_geo_col: 5
  beta_geo_limit: 3
  beta_geo_self: 3
  beta_fin_col: 4
  beta_fin_limit: 3
  beta_fin_self: 2
  alpha_b: 0.8462013890839074
  B_min: 0.17553773096370168
  B_max: 7.606841028798223
  r_shift: 0.08753470470724939
  ex_factor: 8.255054820509287
  w_goal_position: 1.0
  w_goal_orientation: 5.0
meta:
  planner: panda
  spec_hash: 15333ec1cc7ec5844b00c5785b7a34331a4ebafc1076ddafd021e95e7ec01b81
  study: panda-shelf-s0-k1
  trial: 55
  cost: 0.3307010075135375
  objective:
    kind: episodes
    planner: panda
    spec_hash: 15333ec1cc7ec5844b00c5785b7a34331a4ebafc1076ddafd021e95e7ec01b81
    scenario: shelf
    seeds:
    - 0
    weights:
      dist: 0.7
      path: 0.1
      clear: 0.2
    duration: null
  manual_cost: 0.35589340768373445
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
    chosen: trial 55
    cost: 0.32572777762073774
    start_cost: 0.34381097553081263
  scenario: shelf
  dof: 7
