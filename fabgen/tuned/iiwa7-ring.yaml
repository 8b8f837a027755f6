params:
  m_base: 0.08963764996454757
  k_geo_col: 0.03651261333827621
  k_geo_limit: 0.26109063155165596
  k_geo_self: 0.05030061768548611
  k_fin_col: 0.013957387318890683
  k_fin_limit: 0.012091576250454253
  k_fin_self: 0.01746935021937555
  beta_geo_col: 4
  beta_geo_limit: 2
  beta_geo_self: 4
  beta_fin_col: 4
  beta_fin_limit: 1
  beta_fin_self: 5
  alpha_b: 0.34742657235649
  B_min: 0.1023538428446323
  B_max: 10.939735290405327
  r_shift: 0.02176687633862559
  ex_factor: 18.36556152274754
  w_goal_position: 1.0
  w_goal_orientation: 5.0
meta:
  planner: iiwa7
  spec_hash: 9b5d0f09d7a4773e61cafcc2985a9bb115bb6aea8e6dbc80d02fe02db70d3bba
  study: iiwa7-ring-s0-k1
  trial: 35
  cost: 0.30985002775142173
  objective:
    kind: episodes
    planner: iiwa7
    spec_hash: 9b5d0f09d7a4773e61cafcc2985a9bb115bb6aea8e6dbc80d02fe02db70d3bba
    scenario: ring
    seeds:
    - 0
    weights:
      dist: 0.7
      path: 0.1
      clear: 0.2
    duration: null
  manual_cost: 0.40887239609079246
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
    chosen: trial 35
    cost: 0.2975498047616666
    start_cost: 0.34701193768023575
  scenario: ring
  dof: 7
