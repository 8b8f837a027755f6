params:
  m_base: 0.10858920639380702
  k_geo_col: 0.012751317336207725
  k_geo_limit: 0.07488339536194945
  k_geo_self: 0.19611191670698613
  k_fin_col: 0.05916449800321184
  k_fin_limit: 0.16805979021710182
  k_fin_self: 0.5762291031878823
  beta_geo_col: 3
  beta_geo_limit: 2
  beta_geo_self: 1
  beta_fin_col: 4
  beta_fin_limit: 2
  beta_fin_self: 2
  alpha_b: 0.7287746995715708
  B_min: 0.39832243305572596
  B_max: 15.17794453900263
  r_shift: 0.0603110121694346
  ex_factor: 9.372101925820923
  w_goal_position: 1.0
  w_goal_orientation: 5.0
  m_base_x: 0.196717373978428
  m_base_y: 8.696734027556055
  m_rot: 1.6161546728395364
meta:
  planner: boxer_panda_holonomic
  spec_hash: d59b7736593e674b4d9f79ec78ac7449f5a1c6b0f788775ecbbed12231e9ca0a
  study: boxer_panda_holonomic-mobile_reach-s0-k1
  trial: 40
  cost: 0.2936104267446364
  objective:
    kind: episodes
    planner: boxer_panda_holonomic
    spec_hash: d59b7736593e674b4d9f79ec78ac7449f5a1c6b0f788775ecbbed12231e9ca0a
    scenario: mobile_reach
    seeds:
    - 0
    weights:
      dist: 0.7
      path: 0.1
      clear: 0.2
    duration: null
  manual_cost: 0.3693791252278483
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
    chosen: trial 40
    cost: 0.2932812147032716
    start_cost: 0.364060557973431
  scenario: mobile_reach
  dof: 10
