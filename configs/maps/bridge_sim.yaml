# Tag map of the simulated bridge (paper Sec. 4.2): apriltag_ros tag_bundles style
# (tag poses in the bundle frame) plus each bundle's world pose. Bundle frame:
# origin at the bundle centre, z out of the tag plane. Tags 160 mm, gaps 40 mm.
tag_family: tag36h11
tag_bundles:
  - name: takeoff
    world_pose: {x: -1.0, y: 0.0, z: 0.5, qw: 0.5, qx: 0.5, qy: -0.5, qz: -0.5}
    installation_sigma: {position_m: 0.005, rotation_rad: 0.005}
    layout:
      - {id: 0, size: 0.16, x: -0.1, y: 0.1, z: 0.0, qw: 1.0, qx: 0.0, qy: 0.0, qz: 0.0}
      - {id: 1, size: 0.16, x: 0.1, y: 0.1, z: 0.0, qw: 1.0, qx: 0.0, qy: 0.0, qz: 0.0}
      - {id: 2, size: 0.16, x: -0.1, y: -0.1, z: 0.0, qw: 1.0, qx: 0.0, qy: 0.0, qz: 0.0}
      - {id: 3, size: 0.16, x: 0.1, y: -0.1, z: 0.0, qw: 1.0, qx: 0.0, qy: 0.0, qz: 0.0}
  - name: pier_1
    world_pose: {x: 22.0, y: -4.6, z: 4.0, qw: 0.5, qx: 0.5, qy: -0.5, qz: -0.5}
    installation_sigma: {position_m: 0.005, rotation_rad: 0.005}
    layout:
      - {id: 4, size: 0.16, x: -0.1, y: 0.1, z: 0.0, qw: 1.0, qx: 0.0, qy: 0.0, qz: 0.0}
      - {id: 5, size: 0.16, x: 0.1, y: 0.1, z: 0.0, qw: 1.0, qx: 0.0, qy: 0.0, qz: 0.0}
      - {id: 6, size: 0.16, x: -0.1, y: -0.1, z: 0.0, qw: 1.0, qx: 0.0, qy: 0.0, qz: 0.0}
      - {id: 7, size: 0.16, x: 0.1, y: -0.1, z: 0.0, qw: 1.0, qx: 0.0, qy: 0.0, qz: 0.0}
  - name: pier_2
    world_pose: {x: 47.0, y: -4.6, z: 4.0, qw: 0.5, qx: 0.5, qy: -0.5, qz: -0.5}
    installation_sigma: {position_m: 0.005, rotation_rad: 0.005}
    layout:
      - {id: 8, size: 0.16, x: -0.1, y: 0.1, z: 0.0, qw: 1.0, qx: 0.0, qy: 0.0, qz: 0.0}
      - {id: 9, size: 0.16, x: 0.1, y: 0.1, z: 0.0, qw: 1.0, qx: 0.0, qy: 0.0, qz: 0.0}
      - {id: 10, size: 0.16, x: -0.1, y: -0.1, z: 0.0, qw: 1.0, qx: 0.0, qy: 0.0, qz: 0.0}
      - {id: 11, size: 0.16, x: 0.1, y: -0.1, z: 0.0, qw: 1.0, qx: 0.0, qy: 0.0, qz: 0.0}
  - name: pier_3
    world_pose: {x: 72.0, y: -4.6, z: 4.0, qw: 0.5, qx: 0.5, qy: -0.5, qz: -0.5}
    installation_sigma: {position_m: 0.005, rotation_rad: 0.005}
    layout:
      - {id: 12, size: 0.16, x: -0.1, y: 0.1, z: 0.0, qw: 1.0, qx: 0.0, qy: 0.0, qz: 0.0}
      - {id: 13, size: 0.16, x: 0.1, y: 0.1, z: 0.0, qw: 1.0, qx: 0.0, qy: 0.0, qz: 0.0}
      - {id: 14, size: 0.16, x: -0.1, y: -0.1, z: 0.0, qw: 1.0, qx: 0.0, qy: 0.0, qz: 0.0}
      - {id: 15, size: 0.16, x: 0.1, y: -0.1, z: 0.0, qw: 1.0, qx: 0.0, qy: 0.0, qz: 0.0}
  - name: pier_4
    world_pose: {x: 97.0, y: -4.6, z: 4.0, qw: 0.5, qx: 0.5, qy: -0.5, qz: -0.5}
    installation_sigma: {position_m: 0.005, rotation_rad: 0.005}
    layout:
      - {id: 16, size: 0.16, x: -0.1, y: 0.1, z: 0.0, qw: 1.0, qx: 0.0, qy: 0.0, qz: 0.0}
      - {id: 17, size: 0.16, x: 0.1, y: 0.1, z: 0.0, qw: 1.0, qx: 0.0, qy: 0.0, qz: 0.0}
      - {id: 18, size: 0.16, x: -0.1, y: -0.1, z: 0.0, qw: 1.0, qx: 0.0, qy: 0.0, qz: 0.0}
      - {id: 19, size: 0.16, x: 0.1, y: -0.1, z: 0.0, qw: 1.0, qx: 0.0, qy: 0.0, qz: 0.0}
