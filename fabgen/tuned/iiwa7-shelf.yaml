params:
  m_base: 0.2
  k_geo_col: 0.03
  k_geo_limit: 0.3
  k_geo_self: 0.03
  k_fin_col: 0.03
  k_fin_limit: 0.05
  k_fin_self: 0.03
  beta_geo_col: 3
  beta_geo_limit: 2
  beta_geo_self: 3
  beta_fin_col: 3
  beta_fin_limit: 3
  beta_fin_self: 3
  alpha_b: 0.5
  B_min: 0.01
  B_max: 6.5
  r_shift: 0.05
  ex_factor: 15.0
  w_goal_position: 1.0
  w_goal_orientation: 5.0
meta:
  planner: iiwa7
  spec_hash: 9b5d0f09d7a4773e61cafcc2985a9bb115bb6aea8e6dbc80d02fe02db70d3bba
  study: iiwa7-shelf-s0-k1
  trial: 0
  cost: 0.4469681155830985
  objective:
    kind: episodes
    planner: iiwa7
    spec_hash: 9b5d0f09d7a4773e61cafcc2985a9bb115bb6aea8e6dbc80d02fe02db70d3bba
    scenario: shelf
    seeds:
    - 0
    weights:
      dist: 0.7
      path: 0.1
      clear: 0.2
    duration: null
  manual_cost: 0.4469681155830985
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
    chosen: start
    cost: 0.5029909920220683
    start_cost: 0.5029909920220683
  scenario: shelf
  dof: 7
