params:
  m_base: 0.03876427426996604
  k_geo_col: 0.2612906662598682
  k_geo_limit: 0.012480356408649286
  k_geo_self: 0.022386849512673446
  k_fin_col: 0.15912463477310695
  k_fin_limit: 0.03582464366221646
  k_fin_self: 0.4854880550296173
  beta_geo_col: 5
  beta_geo_limit: 4
  beta_geo_self: 3
  beta_fin_col: 5
  beta_fin_limit: 2
  beta_fin_self: 2
  alpha_b: 0.6849553680952845
  B_min: 0.8391998508614827
  B_max: 12.20800785469714
  r_shift: 0.04271380864501103
  ex_factor: 18.820785479228267
  w_goal_position: 1.0
  w_goal_orientation: 5.0
  m_base_x: 0.2728730429868766
  m_base_y: 2.374780720507083
  m_rot: 0.19937483040350737
meta:
  planner: boxer_panda
  spec_hash: 37c94d9fad03029622a62cfc65131f21e240e9a35af333d077e608e04d255ac3
  study: boxer_panda-mobile_reach-s0-k1
  trial: 58
  cost: 0.30977974748571313
  objective:
    kind: episodes
    planner: boxer_panda
    spec_hash: 37c94d9fad03029622a62cfc65131f21e240e9a35af333d077e608e04d255ac3
    scenario: mobile_reach
    seeds:
    - 0
    weights:
      dist: 0.7
      path: 0.1
      clear: 0.2
    duration: null
  manual_cost: 0.4101895450191885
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
    cost: 0.32225186962855995
    start_cost: 0.36388797988939703
  scenario: mobile_reach
  dof: 10
