params:
  m_base: 0.15112211977974926
  k_geo_col: 0.018279790075563945
  k_geo_limit: 0.016917283517517485
  k_geo_self: 0.03467026791712735
  k_fin_col: 0.011045271855940056
  k_fin_limit: 0.011455787657721041
  k_fin_self: 0.16505718853381987
  beta_geo_col: 4
  beta_geo_limit: 4
  beta_geo_self: 2
  beta_fin_col: 3
  beta_fin_limit: 5
  beta_fin_self: 3
  alpha_b: 0.8939424396900779
  B_min: 0.0843874078561211
  B_max: 8.38662426676383
  r_shift: 0.05383135381120718
  ex_factor: 14.206043608019774
  w_goal_position: 1.0
  w_goal_orientation: 5.0
meta:
  planner: panda
  spec_hash: 15333ec1cc7ec5844b00c5785b7a34331a4ebafc1076ddafd021e95e7ec01b81
  study: panda-table-s0-k1
  trial: 27
  cost: 0.3006544910058013
  objective:
    kind: episodes
    planner: panda
    spec_hash: 15333ec1cc7ec5844b00c5785b7a34331a4ebafc1076ddafd021e95e7ec01b81
    scenario: table
    seeds:
    - 0
    weights:
      dist: 0.7
      path: 0.1
      clear: 0.2
    duration: null
  manual_cost: 0.3049381638340276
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
    chosen: trial 27
    cost: 0.3065078668691038
    start_cost: 0.30936034896567394
  scenario: table
  dof: 7
