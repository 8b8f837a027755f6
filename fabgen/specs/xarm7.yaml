# UFactory xArm7 (a 7-DoF stand-in for the paper's Kuka iiwa 7).
name: xarm7
robot: xarm7
collision_spheres:
  - {link: link3, radius: 0.1}
  - {link: link4, radius: 0.08}
  - {link: link5, radius: 0.08}
  - {link: link6, radius: 0.08}
  - {link: link_eef, radius: 0.08}
  - {link: link2, radius: 0.1, obstacles: false}
self_collision_pairs:
  - [link_eef, link2]
max_obstacles: 10
# the table top (a plane) and a shelf (four boxes) of the table and shelf scenarios
max_planes: 1
max_boxes: 4
goal:
  link: link_eef
  orientation: {axis: [0, 0, 1], length: 0.1}
