params:
  m_base: 0.7114632951687644
  k_geo_col: 0.23639016104134303
  k_geo_limit: 0.4203380650506111
  k_geo_self: 0.023811585841605157
  k_fin_col: 0.5542938083058524
  k_fin_limit: 0.16572198690875486
  k_fin_self: 0.01225004575177072
  beta_geo_col: 5
  beta_geo_limit: 2
  beta_geo_self: 1
  beta_fin_col: 5
  beta_fin_limit: 1
  beta_fin_self: 4
  alpha_b: 0.7286834481308988
  B_min: 0.521486219085274
  B_max: 5.806664673813409
  r_shift: 0.06513040687221917
  ex_factor: 25.878313163219875
  w_goal_position: 1.0
  w_goal_orientation: 5.0
meta:
  planner: iiwa7
  spec_hash: 9b5d0f09d7a4773e61cafcc2985a9bb115bb6aea8e6dbc80d02fe02db70d3bba
  study: iiwa7-table-s0-k1
  trial: 52
  cost: 0.25917079478628724
  objective:
    kind: episodes
    planner: iiwa7
    spec_hash: 9b5d0f09d7a4773e61cafcc2985a9bb115bb6aea8e6dbc80d02fe02db70d3bba
    scenario: table
    seeds:
    - 0
    weights:
      dist: 0.7
      path: 0.1
      clear: 0.2
    duration: null
  manual_cost: 0.32406499468588074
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
    chosen: trial 52
    cost: 0.21101568327257497
    start_cost: 0.22389225275729646
  scenario: table
  dof: 7
