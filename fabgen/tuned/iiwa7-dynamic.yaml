params:
  m_base: 0.7430027448449498
  k_geo_col: 0.6129803589472588
  k_geo_limit: 0.4214960739732106
  k_geo_self: 0.028127069832664095
  k_fin_col: 0.7368037959942446
  k_fin_limit: 0.031051919091742326
  k_fin_self: 0.2675651386936821
  beta_geo_col: 2
  beta_geo_limit: 3
  beta_geo_self: 5
  beta_fin_col: 1
  beta_fin_limit: 2
  beta_fin_self: 5
  alpha_b: 0.5318336527307744
  B_min: 0.09083363743057277
  B_max: 15.05911469655039
  r_shift: 0.09867729509557306
  ex_factor: 22.700909717014763
  w_goal_position: 1.0
  w_goal_orientation: 5.0
meta:
  planner: iiwa7
  spec_hash: 9b5d0f09d7a4773e61cafcc2985a9bb115bb6aea8e6dbc80d02fe02db70d3bba
  study: iiwa7-dynamic-s0-k1
  trial: 58
  cost: 0.3118936560630821
  objective:
    kind: episodes
    planner: iiwa7
    spec_hash: 9b5d0f09d7a4773e61cafcc2985a9bb115bb6aea8e6dbc80d02fe02db70d3bba
    scenario: dynamic
    seeds:
    - 0
    weights:
      dist: 0.7
      path: 0.1
      clear: 0.2
    duration: null
  manual_cost: 0.667100644416107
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
    chosen: trial 58
    cost: 0.44446535520968417
    start_cost: 0.6581440380674368
  scenario: dynamic
  dof: 7
