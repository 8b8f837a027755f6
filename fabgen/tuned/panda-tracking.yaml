params:
  m_base: 0.12651083315735162
  k_geo_col: 0.017121487463985854
  k_geo_limit: 0.01970910710798071
  k_geo_self: 0.3180704536610744
  k_fin_col: 0.2112964157029167
  k_fin_limit: 0.03644876990511015
  k_fin_self: 0.1432061730203368
  beta_geo_col: 1
  beta_geo_limit: 4
  beta_geo_self: 2
  beta_fin_col: 4
  beta_fin_limit: 5
  beta_fin_self: 4
  alpha_b: 0.8970704973714568
  B_min: 0.873715932609658
  B_max: 19.41601801281681
  r_shift: 0.014542342315182984
  ex_factor: 16.5492072121111
  w_goal_position: 1.0
  w_goal_orientation: 5.0
meta:
  planner: panda
  spec_hash: 15333ec1cc7ec5844b00c5785b7a34331a4ebafc1076ddafd021e95e7ec01b81
  study: panda-tracking-s0-k1
  trial: 54
  cost: 0.33166851505376754
  objective:
    kind: episodes
    planner: panda
    spec_hash: 15333ec1cc7ec5844b00c5785b7a34331a4ebafc1076ddafd021e95e7ec01b81
    scenario: tracking
    seeds:
    - 0
    weights:
      dist: 0.7
      path: 0.1
      clear: 0.2
    duration: null
  manual_cost: 0.3537868803662682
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
    chosen: trial 54
    cost: 0.3583573657588271
    start_cost: 0.3819254868851096
  scenario: tracking
  dof: 7
