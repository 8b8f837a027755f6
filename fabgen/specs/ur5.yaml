# Universal Robots UR5, spheres on the forearm and wrist like the Panda's.
name: ur5
robot: ur5
collision_spheres:
  - {link: forearm_link, radius: 0.08}
  - {link: wrist_1_link, radius: 0.08}
  - {link: wrist_2_link, radius: 0.08}
  - {link: wrist_3_link, radius: 0.08}
  - {link: tool0, radius: 0.08}
  - {link: upper_arm_link, radius: 0.1, obstacles: false}
self_collision_pairs:
  - [tool0, upper_arm_link]
max_obstacles: 10
# the table top (a plane) and a shelf (four boxes) of the table and shelf scenarios
max_planes: 1
max_boxes: 4
goal:
  link: tool0
  orientation: {axis: [0, 0, 1], length: 0.1}
