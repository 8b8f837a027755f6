params:
  m_base: 0.10655503989444026
  k_geo_col: 0.19078817152485394
  k_geo_limit: 0.042589540939958946
  k_geo_self: 0.051018709370282966
  k_fin_col: 0.7171508346100883
  k_fin_limit: 0.3823040192838265
  k_fin_self: 0.06250750999555554
  beta_geo_col: 4
  beta_geo_limit: 5
  beta_geo_self: 5
  beta_fin_col: 4
  beta_fin_limit: 3
  beta_fin_self: 2
  alpha_b: 0.7451276437146248
  B_min: 0.9467196746363903
  B_max: 18.861225329777476
  r_shift: 0.03342464427651001
  ex_factor: 13.227634779376851
  w_goal_position: 1.0
  w_goal_orientation: 5.0
  m_base_x: 0.06266797623548796
  m_base_y: 2.476241209400904
  m_rot: 0.0866564011718777
meta:
  planner: boxer_panda_holonomic
  spec_hash: d59b7736593e674b4d9f79ec78ac7449f5a1c6b0f788775ecbbed12231e9ca0a
  study: boxer_panda_holonomic-mobile_picking-s0-k1
  trial: 55
  cost: 0.3090958855922875
  objective:
    kind: episodes
    planner: boxer_panda_holonomic
    spec_hash: d59b7736593e674b4d9f79ec78ac7449f5a1c6b0f788775ecbbed12231e9ca0a
    scenario: mobile_picking
    seeds:
    - 0
    weights:
      dist: 0.7
      path: 0.1
      clear: 0.2
    duration: null
  manual_cost: 0.3763331044082927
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
    cost: 0.31275818075359996
    start_cost: 0.38130999928061476
  scenario: mobile_picking
  dof: 10
