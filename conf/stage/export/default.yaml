_target_: lightsq.stages.export.Export
n_lat: 24   # tessellation of each superquadric in primitives.glb
n_lon: 48
