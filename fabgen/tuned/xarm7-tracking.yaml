params:
  m_base: 0.10260153054302194
  k_geo_col: 0.6132217418869471
  k_geo_limit: 0.12837948639954183
  k_geo_self: 0.010030864166946443
  k_fin_col: 0.025315221565470197
  k_fin_limit: 0.01158026350463399
  k_fin_self: 0.2935646864148003
  beta_geo_col: 2
  beta_geo_limit: 5
  beta_geo_self: 1
  beta_fin_col: 5
  beta_fin_limit: 5
  beta_fin_self: 4
  alpha_b: 0.9022023037362994
  B_min: 0.4268590933441397
  B_max: 19.268221567301964
  r_shift: 0.03620168708578875
  ex_factor: 27.274477937068816
  w_goal_position: 1.0
  w_goal_orientation: 5.0
meta:
  planner: xarm7
  spec_hash: 648b63851c918baf610f634b688bddbf681a8716fda34f629f8ee342ed859025
  study: xarm7-tracking-s0-k1
  trial: 50
  cost: 0.3939474451164243
  objective:
    kind: episodes
    planner: xarm7
    spec_hash: 648b63851c918baf610f634b688bddbf681a8716fda34f629f8ee342ed859025
    scenario: tracking
    seeds:
    - 0
    weights:
      dist: 0.7
      path: 0.1
      clear: 0.2
    duration: null
  manual_cost: 0.4170870630033867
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
    chosen: trial 50
    cost: 0.39671934397825664
    start_cost: 0.41850383199308067
  scenario: tracking
  dof: 7
