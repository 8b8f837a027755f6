params:
  m_base: 0.07189874081391215
  k_geo_col: 0.3631117391471448
  k_geo_limit: 0.010554885343808204
  k_geo_self: 0.01925296065601718
  k_fin_col: 0.010574448312501332
  k_fin_limit: 0.03181094818785836
  k_fin_self: 0.04163905327146014
  beta_geo_col: 4
  beta_geo_limit: 3
  beta_geo_self: 2
  beta_fin_col: 2
  beta_fin_limit: 4
  beta_fin_self: 3
  alpha_b: 0.7279809940729238
  B_min: 0.17541648452041966
  B_max: 8.96524087920999
  r_shift: 0.060928671629772425
  ex_factor: 13.371841113467934
  w_goal_position: 1.0
  w_goal_orientation: 5.0
meta:
  planner: xarm7
  spec_hash: 648b63851c918baf610f634b688bddbf681a8716fda34f629f8ee342ed859025
  study: xarm7-ring-s0-k1
  trial: 41
  cost: 0.28617095520658997
  objective:
    kind: episodes
    planner: xarm7
    spec_hash: 648b63851c918baf610f634b688bddbf681a8716fda34f629f8ee342ed859025
    scenario: ring
    seeds:
    - 0
    weights:
      dist: 0.7
      path: 0.1
      clear: 0.2
    duration: null
  manual_cost: 0.2941876791910202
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
    chosen: trial 41
    cost: 0.28068100415419966
    start_cost: 0.28874539995435416
  scenario: ring
  dof: 7
