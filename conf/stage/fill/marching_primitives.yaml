_target_: lightsq.stages.fill.MarchingPrimitivesFill
truncation_voxels: 1.2  # Marching-Primitives' TSDF truncation, in voxels
max_primitives: 200
seed: ${seed}
