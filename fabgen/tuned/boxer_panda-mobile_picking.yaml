params:
  m_base: 0.015525518927189202
  k_geo_col: 0.09424689621612403
  k_geo_limit: 0.08153317803271799
  k_geo_self: 0.06955169581898439
  k_fin_col: 0.07942787959970535
  k_fin_limit: 0.020111809333268595
  k_fin_self: 0.6446127968659229
  beta_geo_col: 4
  beta_geo_limit: 3
  beta_geo_self: 2
  beta_fin_col: 4
  beta_fin_limit: 4
  beta_fin_self: 2
  alpha_b: 0.9299598083622487
  B_min: 0.6201574760234163
  B_max: 18.098676429802985
  r_shift: 0.01630742752466208
  ex_factor: 20.556469152050827
  w_goal_position: 1.0
  w_goal_orientation: 5.0
  m_base_x: 0.04621202059176858
  m_base_y: 9.53137285538322
  m_rot: 0.35091001864852445
meta:
  planner: boxer_panda
  spec_hash: 37c94d9fad03029622a62cfc65131f21e240e9a35af333d077e608e04d255ac3
  study: boxer_panda-mobile_picking-s0-k1
  trial: 35
  cost: 0.31881901376269434
  objective:
    kind: episodes
    planner: boxer_panda
    spec_hash: 37c94d9fad03029622a62cfc65131f21e240e9a35af333d077e608e04d255ac3
    scenario: mobile_picking
    seeds:
    - 0
    weights:
      dist: 0.7
      path: 0.1
      clear: 0.2
    duration: null
  manual_cost: 0.40382456541312206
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
    cost: 0.3271024410334947
    start_cost: 0.38245370952158025
  scenario: mobile_picking
  dof: 10
