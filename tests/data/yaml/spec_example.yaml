# the reference's example scene, as written there (tests/test_yamlscene.py computes it by hand).
# meshes/body.obj exists next to this file; meshes/wheel.obj does not (a finding).
xformtree: 1                  # schema version; optional, 1 is the default
up_axis: Y                    # Y (default) or Z
meters_per_unit: 1.0          # default 1.0
prototypes:                   # optional: subtrees that frames can instance
  wheel:
    mesh: meshes/wheel.obj
frames:
  - name: car                 # [A-Za-z_][A-Za-z0-9_]*, unique among siblings
    translate: [0, 0, 0]      # TRS form, all keys optional
    rotate: [0, 0, 90]        # degrees about X, Y, Z (always in that order, as USD, Maya, Blender)
    rotate_order: xyz         # which is applied first: xyz (default) … zyx, as USD's rotateXYZ…
    scale: [1, 1, 1]          # or one number
    pivot: [0, 0, 0]          # rotate and scale about this local point
    mesh: meshes/body.obj     # optional geometry, path relative to this YAML file
    children:
      - {name: wheel_fl, instance: wheel, translate: [1, 0, 1]}
  - name: camera
    parent: car               # flat form: a parent by name or /path instead of nesting
    ops:                      # ordered form, like USD's xformOpOrder
      - translate: [0, 2, -5]
      - about: [0, 1, 0]      # T(p) · (nested ops) · T(-p)
        ops: [{rotate_y: 30}]
      - matrix: [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]
  - name: drone
    keyframes:                # optional animation, sampled with --time
      - {time: 0,  translate: [0, 2, -5], orient: [1, 0, 0, 0]}
      - {time: 24, translate: [4, 2, -5], orient: [0.7071068, 0, 0.7071068, 0]}
