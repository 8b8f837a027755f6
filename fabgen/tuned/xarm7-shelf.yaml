params:
  m_base: 0.011443490669129988
  k_geo_col: 0.6641878162849726
  k_geo_limit: 0.021369634246427908
  k_geo_self: 0.027821493274329524
  k_fin_col: 0.01885267434382808
  k_fin_limit: 0.02721238420957239
  k_fin_self: 0.10134174854871199
  beta_geo_col: 5
  beta_geo_limit: 4
  beta_geo_self: 2
  beta_fin_col: 2
  beta_fin_limit: 3
  beta_fin_self: 3
  alpha_b: 0.7784398427272252
  B_min: 0.046699626977446895
  B_max: 8.376444360852147
  r_shift: 0.05067764777980851
  ex_factor: 16.751676981976033
  w_goal_position: 1.0
  w_goal_orientation: 5.0
meta:
  planner: xarm7
  spec_hash: 648b63851c918baf610f634b688bddbf681a8716fda34f629f8ee342ed859025
  study: xarm7-shelf-s0-k1
  trial: 28
  cost: 0.2976555177786151
  objective:
    kind: episodes
    planner: xarm7
    spec_hash: 648b63851c918baf610f634b688bddbf681a8716fda34f629f8ee342ed859025
    scenario: shelf
    seeds:
    - 0
    weights:
      dist: 0.7
      path: 0.1
      clear: 0.2
    duration: null
  manual_cost: 0.3248663687832579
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
    chosen: trial 28
    cost: 0.2901293477774849
    start_cost: 0.3111966534735377
  scenario: shelf
  dof: 7
