params:
  m_base: 0.015174482362428285
  k_geo_col: 0.08117630465062062
  k_geo_limit: 0.012334798879510103
  k_geo_self: 0.06455687689833317
  k_fin_col: 0.018352053297072842
  k_fin_limit: 0.010341243223317849
  k_fin_self: 0.19401896397219923
  beta_geo_col: 4
  beta_geo_limit: 4
  beta_geo_self: 3
  beta_fin_col: 4
  beta_fin_limit: 2
  beta_fin_self: 4
  alpha_b: 0.5339735817490713
  B_min: 0.29417472346768025
  B_max: 6.228921044021195
  r_shift: 0.08329674564319371
  ex_factor: 22.64379219396404
  w_goal_position: 1.0
  w_goal_orientation: 5.0
meta:
  planner: panda
  spec_hash: 15333ec1cc7ec5844b00c5785b7a34331a4ebafc1076ddafd021e95e7ec01b81
  study: panda-ring-s0-k1
  trial: 53
  cost: 0.3030469735512715
  objective:
    kind: episodes
    planner: panda
    spec_hash: 15333ec1cc7ec5844b00c5785b7a34331a4ebafc1076ddafd021e95e7ec01b81
    scenario: ring
    seeds:
    - 0
    weights:
      dist: 0.7
      path: 0.1
      clear: 0.2
    duration: null
  manual_cost: 0.3153870927074602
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
    chosen: trial 53
    cost: 0.3024273989845421
    start_cost: 0.3186913792850411
  scenario: ring
  dof: 7
