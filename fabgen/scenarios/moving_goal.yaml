# A user scenario for the Panda (format: fabgen/scenarios/files.py): the goal moves on a seeded smooth closed path
# (peak speed 0.1 m/s, spanning +-extent about its middle) past a static sphere; the planner gets the goal's
# velocity and acceleration, and the episode reports the tracking lag (mean goal distance over its last half).
#   fabgen sim generated/panda --scenario fabgen/scenarios/moving_goal.yaml
name: moving_goal
duration: 30.0
goal:
  position: [0.6, 0.0, 0.62]
  direction: [1.0, 0.0, 0.0]
  path: {type: smooth, seed: 11, extent: [0.04, 0.12, 0.05], speed: 0.1}
obstacles:
  - {position: [0.45, 0.3, 0.85], radius: 0.08}
