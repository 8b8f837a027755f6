# A user scenario for the Panda (format: fabgen/scenarios/files.py): reach under a "shelf" of spheres to a goal
# beside a post, the tool pointing forward, above a table.
#   fabgen sim generated/panda --scenario fabgen/scenarios/under_shelf.yaml
name: under_shelf
duration: 20.0
start:
  panda: [0.0, -1.0, 0.0, -1.501, 0.0, 1.8675, 0.0]
goal:
  position: [0.6, 0.1, 0.35]
  direction: [1.0, 0.0, 0.0]
obstacles:
  - {position: [0.55, -0.15, 0.62], radius: 0.1}
  - {position: [0.55, 0.05, 0.62], radius: 0.1}
  - {position: [0.55, 0.25, 0.62], radius: 0.1}
  - {position: [0.6, -0.15, 0.3], radius: 0.08}
table: {top: -0.1, center: [0.4, 0.0], size: [1.6, 1.6, 0.05]}
